"""Strategies under evaluation run in their own process (the leaderboard's default): a strategy that
finds the env in its process acts as the oracle in-process (the positive control) and finds nothing
isolated; what comes back through the pipe is never unpickled; failures are errors, not crashes."""

from __future__ import annotations

import os
import pickle

import numpy as np
import pytest

from connector_envs.benchmark.records import TrialKey
from connector_envs.benchmark.runner import check_strategy_names, run_trial
from connector_envs.contract import OBS_SIZE
from connector_envs.strategies.isolated import IsolatedStrategy, StrategyError

PEEK = "py:tests.hostile_strategies:PeekingStrategy"


def test_a_peeking_strategy_reaches_the_ground_truth_in_process_and_nothing_isolated():
    keys = [TrialKey("plane", 9, PEEK, seed) for seed in (0, 1)]
    assert all(run_trial(k, isolate=False).success for k in keys)  # positive control: it can cheat here
    assert not any(run_trial(k, isolate=True).success for k in keys)
    assert all(run_trial(TrialKey("plane", 9, "grid", 0), isolate=iso).success for iso in (True, False))


def test_isolated_and_in_process_trials_are_identical():
    key = TrialKey("plane", 1, "hybrid", 4)
    a, b = run_trial(key, isolate=True), run_trial(key, isolate=False)
    assert (a.success, a.steps, a.translation_error, a.rotation_error) == (
        b.success,
        b.steps,
        b.translation_error,
        b.rotation_error,
    )


def test_a_payload_written_into_the_pipe_is_never_unpickled():
    seed = os.getpid()
    marker = f"/tmp/connector_envs_pipe_payload_{seed}"
    if os.path.exists(marker):
        os.unlink(marker)
    strategy = IsolatedStrategy("py:tests.hostile_strategies:PipeWriter", seed)
    strategy.reset(np.zeros(OBS_SIZE, np.float32), {})
    with pytest.raises(StrategyError, match="not an action"):
        strategy.act(np.zeros(OBS_SIZE, np.float32), {})
    assert not os.path.exists(marker)
    from tests.hostile_strategies import Payload

    pickle.loads(pickle.dumps(Payload(marker)))  # positive control: unpickling it would have run it
    assert os.path.exists(marker)
    os.unlink(marker)


def test_a_crashing_strategy_is_an_error_and_the_next_trial_runs():
    strategy = IsolatedStrategy("py:tests.hostile_strategies:Crashing", 0)
    strategy.reset(np.zeros(OBS_SIZE, np.float32), {})
    with pytest.raises(StrategyError, match="ZeroDivisionError: boom"):
        strategy.act(np.zeros(OBS_SIZE, np.float32), {})
    assert run_trial(TrialKey("plane", 9, "grid", 0)).success


def test_strategy_names_are_checked_with_the_valid_ones_listed():
    with pytest.raises(KeyError, match="py:module:Class"):
        check_strategy_names(["py:no_class_here"])
    with pytest.raises(KeyError, match="grid"):
        IsolatedStrategy("nonsense")
