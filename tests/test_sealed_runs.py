"""A sealed run that has to span machines or sessions: it resumes under its pending secret where that
secret is, reveals what it ran when stopped cleanly (``time_limit``) or afterwards (``reveal_pending``), and
never counts records whose secret nobody holds (they could not be reproduced)."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from connector_envs.benchmark import leaderboard as leaderboard_module
from connector_envs.benchmark import load_records, run_leaderboard
from connector_envs.benchmark.leaderboard import _stop_at_an_operation, reveal_pending, seed_mode
from connector_envs.benchmark.records import TrialKey, protocol_of_record
from connector_envs.benchmark.runner import run_batches, run_trial
from connector_envs.benchmark.seal import secrets_of, state_folder
from connector_envs.protocol import PAPER

RUN = dict(tasks=["plane"], strategies=["grid", "random"], operations=[1, 9], progress=False, isolate=False)


@pytest.fixture(autouse=True)
def _own_state_folder(tmp_path, monkeypatch):
    """Pending secrets of these runs in a folder of their own (this machine's stays untouched)."""
    monkeypatch.setenv("XDG_STATE_HOME", str(tmp_path / "state"))


def _interrupted_run(out: Path, monkeypatch) -> None:
    """A run into ``out`` that dies after writing its first batch, as a killed runner would (no clean stop):
    operation 1's trials of both strategies written, its secret left pending."""
    real = leaderboard_module.run_batches

    def dying(batches, protocol, workers, backend, write, *args):
        def write_once(records):
            write(records)
            raise KeyboardInterrupt

        return real(batches, protocol, workers, backend, write_once, *args)

    with monkeypatch.context() as patched:
        patched.setattr(leaderboard_module, "run_batches", dying)
        with pytest.raises(KeyboardInterrupt):
            run_leaderboard(out, trials=2, **RUN)
    assert len(load_records(out / "trials.jsonl")) == 4 and len(_seals(out)) == 1


def _seals(out: Path) -> set[str]:
    return {r.seal for r in load_records(out / "trials.jsonl")}


def _reproduces(out: Path, seal: str) -> bool:
    secret = secrets_of(json.loads((out / "settings.json").read_text()))[seal]
    r = next(r for r in load_records(out / "trials.jsonl") if r.seal == seal)
    again = run_trial(TrialKey(r.task, r.operation, r.strategy, r.seed), protocol_of_record(r), secret=secret)
    return (again.success, again.steps, again.translation_error) == (r.success, r.steps, r.translation_error)


def test_an_interrupted_sealed_run_resumes_under_its_pending_secret(tmp_path, monkeypatch):
    out = tmp_path / "run"
    _interrupted_run(out, monkeypatch)
    (out / "settings.json").unlink()  # as an older version left it: the mode is read from the records
    assert seed_mode(out) == "sealed"
    board = run_leaderboard(out, trials=2, **RUN)
    assert board["trials"] == 8 and board["settings"]["missing"] == 0
    assert len(_seals(out)) == 1  # the pending secret carried on: one seal, every pair intact
    assert len(load_records(out / "trials.jsonl")) == 8  # the first batch did not run again


def test_records_whose_secret_nobody_holds_are_not_counted_and_run_again(tmp_path, monkeypatch):
    out = tmp_path / "run"
    _interrupted_run(out, monkeypatch)
    (lost,) = _seals(out)
    monkeypatch.setenv("XDG_STATE_HOME", str(tmp_path / "another-machine"))  # the pending secret is not here
    with pytest.warns(UserWarning, match=f"4 records under seals {lost}.*cannot be reproduced"):
        board = run_leaderboard(out, trials=2, **RUN)
    assert board["trials"] == 8 and board["settings"]["seals"] != [lost]
    assert len(board["settings"]["seals"]) == 1  # all eight counted trials under the new seal
    assert len(load_records(out / "trials.jsonl")) == 12  # the four lost ones stay in the file, uncounted


def test_reveal_after_an_interruption_makes_the_trials_reproducible_and_the_rest_runs_under_a_new_seal(
    tmp_path, monkeypatch
):
    out = tmp_path / "run"
    _interrupted_run(out, monkeypatch)
    (first,) = _seals(out)
    assert reveal_pending(out) == first
    assert not list(state_folder().glob("*.secret"))  # spent: no copy left pending
    assert _reproduces(out, first)
    with pytest.raises(FileNotFoundError, match="no pending secret"):
        reveal_pending(out)  # nothing left to reveal
    board = run_leaderboard(out, trials=2, **RUN)
    assert board["trials"] == 8 and len(board["settings"]["seals"]) == 2


class _Clock:
    """A monotonic clock that jumps past any deadline after its first ``calm`` readings."""

    def __init__(self, calm: int):
        self.readings, self.calm = 0, calm

    def monotonic(self) -> float:
        self.readings += 1
        return 0.0 if self.readings <= self.calm else 1e9


def test_a_time_limit_stops_at_an_operations_end_and_reveals_what_ran(tmp_path, monkeypatch):
    out = tmp_path / "run"
    # readings: the deadline, then operation 1's first batch; the clock has jumped by operation 9
    monkeypatch.setattr(leaderboard_module, "time", _Clock(calm=2))
    board = run_leaderboard(out, trials=5, time_limit=60.0, **RUN)  # operation 1: 10 trials, two batches
    monkeypatch.setattr(leaderboard_module, "time", __import__("time"))
    records = load_records(out / "trials.jsonl")
    assert {(r.operation, r.strategy) for r in records} == {(1, "grid"), (1, "random")}
    assert len(records) == 10 and board["settings"]["missing"] == 10  # the second batch of 1 ran, 9 did not
    (first,) = _seals(out)
    assert list(json.loads((out / "settings.json").read_text())["seals"]) == [first]
    assert not list(state_folder().glob("*.secret")) and _reproduces(out, first)
    board = run_leaderboard(out, trials=5, **RUN)
    assert (
        board["trials"] == 20 and board["settings"]["missing"] == 0 and len(board["settings"]["seals"]) == 2
    )
    by_op = {op: {r.seal for r in load_records(out / "trials.jsonl") if r.operation == op} for op in (1, 9)}
    assert all(len(s) == 1 for s in by_op.values()) and by_op[1] != by_op[9]  # each operation under one seal


def test_the_stop_comes_only_between_operations_and_each_batch_is_asked_once():
    clock = _Clock(calm=1)  # the deadline passes right after the first operation starts
    stop = _stop_at_an_operation(deadline=1.0)
    monkey_time = leaderboard_module.time
    leaderboard_module.time = clock  # type: ignore[assignment]
    try:
        a = [TrialKey("plane", 1, "grid", 10_000)]
        b = [TrialKey("plane", 9, "grid", 10_000)]
        assert [stop(a), stop(a), stop(b)] == [False, False, True]
    finally:
        leaderboard_module.time = monkey_time
    asked: list[int] = []
    batches = [[TrialKey("plane", 1, "random", 10_000 + i)] for i in range(3)]
    written: list = []

    def stop_before(batch):
        asked.append(batch[0].seed)
        return batch[0].seed == 10_002

    complete = run_batches(batches, PAPER, 2, "thread", written.extend, False, None, 600.0, None, stop_before)
    assert (
        not complete and [r.seed for r in written] == [10_000, 10_001] and asked == [10_000, 10_001, 10_002]
    )
    alone: list = []
    assert run_batches(batches[:2], PAPER, 1, "process", alone.extend, False)  # positive control: no stop
    # two threads of one operation each step an env of their own (one shared MuJoCo data crashed)
    assert [(r.steps, r.translation_error) for r in written] == [
        (r.steps, r.translation_error) for r in alone
    ]


def _signalled_run(out: Path, state: Path, signum: int) -> tuple[int, list]:
    """A run in a process of its own, sent ``signum`` once its first batch is written."""
    code = (
        "from pathlib import Path\nfrom connector_envs.benchmark import run_leaderboard\n"
        f"run_leaderboard(Path({str(out)!r}), tasks=['plane'], strategies=['random'], trials=40, "
        "operations=[1, 9], progress=False, isolate=False)\n"
    )
    env = {**os.environ, "XDG_STATE_HOME": str(state)}
    proc = subprocess.Popen([sys.executable, "-c", code], env=env, stderr=subprocess.DEVNULL)
    records = out / "trials.jsonl"
    deadline = time.monotonic() + 120
    while not (records.is_file() and records.read_text().count("\n") >= 8):
        assert proc.poll() is None and time.monotonic() < deadline, "the run ended before its first batch"
        time.sleep(0.2)
    proc.send_signal(signum)
    return proc.wait(timeout=120), load_records(records)


def test_a_sigterm_stops_a_run_after_the_trials_in_flight_and_reveals_what_ran(tmp_path):
    out, state = tmp_path / "run", tmp_path / "state"
    rc, records = _signalled_run(out, state, signal.SIGTERM)
    assert rc == 0 and 8 <= len(records) < 80  # stopped early, cleanly
    (seal,) = {r.seal for r in records}
    assert list(json.loads((out / "settings.json").read_text())["seals"]) == [seal]
    assert not list(state.rglob("*.secret")) and _reproduces(out, seal)
    # positive control: a run killed outright leaves its secret pending on this machine, unrevealed
    rc, records = _signalled_run(tmp_path / "killed", state, signal.SIGKILL)
    assert rc == -signal.SIGKILL and records
    assert "seals" not in json.loads((tmp_path / "killed" / "settings.json").read_text())
    assert len(list(state.rglob("*.secret"))) == 1
