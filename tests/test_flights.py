"""Isolated trials in flight together (connector_envs/benchmark/flights.py): a trial's record is the one it
has alone, whatever the trial beside it does; each trial's wall time is its share of the worker's."""

from __future__ import annotations

import dataclasses
import time

import pytest

from connector_envs.benchmark.flights import run_in_flight
from connector_envs.benchmark.records import ASSEMBLY, TrialKey
from connector_envs.benchmark.runner import run_trial
from connector_envs.protocol import PAPER

CRASH, HANG = "py:tests.hostile_strategies:Crashing", "py:tests.hostile_strategies:Hanging"


def _outcomes(records):
    return [dataclasses.replace(r, wall_time=0.0) for r in records]


def test_trials_in_flight_together_record_what_they_record_alone():
    keys = [TrialKey("lego_figure", 7, s, 10 + i) for s in ("grid", "spiral") for i in range(2)]
    keys += [TrialKey("plane", 3, "hybrid", 5), TrialKey("lego_figure", ASSEMBLY, "grid", 2)]
    start = time.perf_counter()
    together = run_in_flight(keys, PAPER, None, 600.0)
    elapsed = time.perf_counter() - start
    alone = [run_trial(k, PAPER, isolate=False) for k in keys]
    assert _outcomes(together) == _outcomes(alone)
    assert len({r.success for r in alone}) == 2 or len({r.steps for r in alone}) > 1  # not all alike
    # each trial's wall time is its share of the worker's time, not the time another trial shared with it;
    # together they are the worker's (but for building the envs, as for a trial run alone)
    shares = sum(r.wall_time for r in together)
    assert 0.7 * elapsed < shares <= elapsed * 1.01 + 0.05, (shares, elapsed)
    assert _outcomes(run_in_flight(keys, PAPER, None, 600.0, in_flight=1)) == _outcomes(alone)
    with pytest.raises(ValueError, match="in_flight"):
        run_in_flight(keys, PAPER, None, 600.0, in_flight=0)


def test_a_failing_strategy_fails_its_trial_not_the_one_beside_it():
    keys = [
        TrialKey("lego_figure", 7, "grid", 10),
        TrialKey("lego_figure", 7, CRASH, 11),
        TrialKey("lego_figure", 7, HANG, 12),
        TrialKey("lego_figure", 7, "grid", 13),
    ]
    records = run_in_flight(keys, PAPER, None, trial_timeout=5.0)
    grid = [run_trial(k, PAPER, isolate=False) for k in (keys[0], keys[3])]
    assert _outcomes([records[0], records[3]]) == _outcomes(grid)
    assert "ZeroDivisionError: boom" in records[1].strategy_fault and not records[1].success
    assert "wall-clock cap" in records[2].strategy_fault and not records[2].success
    assert not records[0].strategy_fault and not records[3].strategy_fault
