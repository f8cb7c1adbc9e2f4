"""The training-side view of the policy inputs (:mod:`connector_envs.strategies.learned` defines them):
a wrapper that extends the observation space and composes residual actions, and the fields a
hyperparameter file may set."""

from __future__ import annotations

from dataclasses import fields
from typing import Any

import gymnasium as gym
import numpy as np

from ..strategies.learned import InputAdapter, PolicyInputs
from .privileged import privileged_features, privileged_space

#: The :class:`PolicyInputs` fields a hyperparameter file sets (the residual base comes from ``--residual``).
HYPERPARAMETER_INPUTS = frozenset(f.name for f in fields(PolicyInputs)) - {"residual"}


class PolicyInputWrapper(gym.Wrapper):
    """Training-side view of an :class:`AssemblyEnv` through :class:`PolicyInputs` (extended observation
    space, residual actions). ``info`` passes through unchanged: the reward and the Monitor read it, the
    base strategy and the policy never do. With ``privileged_critic`` the observation ends in the
    privileged features (:mod:`.privileged`), which only the critic's columns take. With
    ``turn_engaged_screw`` the step in which the screw engages runs the scripted turn to the episode's end
    (``info["handover_steps"]`` more env steps): the policy learns from the decisions it has, not from a
    few hundred steps whose action it does not set. That step's reward is the turn's rewards discounted
    by ``gamma`` (the training's), as an option's return in a semi-Markov decision process: the
    discounted return of every decision is the one of stepping through the turn, while an undiscounted sum
    would charge a turn of 250 steps as if it all happened now (measured: with the env's dense distance
    reward the policy then learned to keep the screw off its hole)."""

    def __init__(self, env: gym.Env, inputs: PolicyInputs, seed: int = 0, gamma: float = 0.99):
        super().__init__(env)
        self.gamma = float(gamma)
        self.adapter = InputAdapter(inputs, seed)
        low, high = env.observation_space.low, env.observation_space.high
        n = inputs.extra
        self.observation_space = gym.spaces.Box(
            np.concatenate([low, -np.ones(n, np.float32)]),
            np.concatenate([high, np.ones(n, np.float32)]),
            dtype=np.float32,
        )
        if inputs.privileged_critic:
            self.observation_space = privileged_space(self.observation_space)
        self.privileged = inputs.privileged_critic
        self.action_space = gym.spaces.Box(-1.0, 1.0, (len(inputs.controlled_axes),), dtype=np.float32)
        self._idle = np.zeros(self.action_space.shape, np.float32)

    def reset(self, **kwargs: Any):
        obs, info = self.env.reset(**kwargs)
        return self._with_privileged(self.adapter.reset(obs, info), info), info

    def step(self, action: Any):
        obs, reward, terminated, truncated, info = self.env.step(self.adapter.action(action))
        policy_input = self.adapter.observe(obs)
        if self.adapter.handing_over and not (terminated or truncated):
            total, steps = float(reward), 0
            while not (terminated or truncated):  # the policy's output is ignored from here on
                obs, reward, terminated, truncated, info = self.env.step(self.adapter.action(self._idle))
                steps += 1
                policy_input, total = self.adapter.observe(obs), total + self.gamma**steps * float(reward)
            reward, info = total, {**info, "handover_steps": steps}
        return self._with_privileged(policy_input, info), reward, terminated, truncated, info

    def _with_privileged(self, policy_input: np.ndarray, info: dict[str, Any]) -> np.ndarray:
        if not self.privileged:
            return policy_input
        return np.concatenate([policy_input, privileged_features(info)])
