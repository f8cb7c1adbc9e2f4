"""The dm_env interface, checked with dm_env's own test mixin, and against the Gymnasium env it wraps."""

from __future__ import annotations

import unittest

import numpy as np
import pytest

dm_env = pytest.importorskip("dm_env")
test_utils = pytest.importorskip("dm_env.test_utils")

from connector_envs.dm import CHANNELS, AssemblyDmEnv  # noqa: E402
from connector_envs.env import AssemblyEnv  # noqa: E402


class AssemblyDmEnvTest(test_utils.EnvironmentTestMixin, unittest.TestCase):
    """dm_env's conformance tests (specs, step types, reset after the last step) on a LEGO operation."""

    def make_object_under_test(self):
        return AssemblyDmEnv("lego_figure", operation=4, insertion_budget=12)

    def make_action_sequence(self):  # long enough to run out of the budget twice: episodes end and restart
        for _ in range(40):
            yield self.make_action()


def test_the_timesteps_are_the_gymnasium_envs_steps_and_a_timeout_is_a_truncation():
    env = AssemblyDmEnv("plane", operation=1, seed=7, insertion_budget=5)
    gym_env = AssemblyEnv("plane", operation=1, insertion_budget=5)
    first = env.reset()
    obs, _ = gym_env.reset(seed=7)
    assert first.first() and first.reward is None
    np.testing.assert_array_equal(np.concatenate(list(first.observation.values())), obs)
    assert list(first.observation) == list(CHANNELS)
    action = np.full(6, 0.1, np.float32)
    for _ in range(5):
        step = env.step(action)
        obs, reward, _, truncated, _ = gym_env.step(action)
        assert step.reward == pytest.approx(reward)
        np.testing.assert_array_equal(np.concatenate(list(step.observation.values())), obs)
    assert truncated and step.last() and step.discount == 1.0  # out of budget: could have gone on
    assert env.step(action).first()  # and the next step starts the next episode (seed 8)
    assert "hidden_offset" not in str(step)  # the ground truth is not in the timestep


def test_success_ends_the_episode_with_discount_zero():
    from connector_envs.strategies import Oracle

    gym_env, oracle, actions = AssemblyEnv("plane", operation=1), Oracle(), []
    obs, info = gym_env.reset(seed=0)  # the oracle's actions, from the ground truth...
    oracle.reset(obs, info)
    done = False
    while not done:
        actions.append(oracle.act(obs, info))
        obs, _, terminated, truncated, info = gym_env.step(actions[-1])
        done = terminated or truncated
    assert terminated and info["is_success"]
    env = AssemblyDmEnv("plane", operation=1, seed=0)  # ...replayed through dm_env: the same episode
    env.reset()
    steps = [env.step(a) for a in actions]
    assert steps[-1].last() and steps[-1].discount == 0.0 and not any(s.last() for s in steps[:-1])
    assert steps[-1].reward > 10  # the success bonus
