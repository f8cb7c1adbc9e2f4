"""A leaderboard a submitted strategy cannot game: each attack of a hostile submitter runs here through the
real runner, with a positive control that shows it works where the defence is off (public seeds, an
unconfined process, an unsigned line, the same process)."""

from __future__ import annotations

import json
import multiprocessing
import os
import time
from pathlib import Path

import numpy as np
import pytest

from connector_envs.benchmark import load_records, run_leaderboard
from connector_envs.benchmark.records import (
    TrialKey,
    model_fingerprint,
    protocol_of_record,
    source_fingerprint,
)
from connector_envs.benchmark.runner import run_trial
from connector_envs.benchmark.seal import state_folder
from connector_envs.benchmark.seeds import env_seed, new_secret, seal_id, strategy_seed
from connector_envs.contract import OBS_SIZE
from connector_envs.strategies.isolated import IsolatedStrategy, StrategyError, make_strategy
from tests import hostile_strategies as hostile

REPLAY = "py:tests.hostile_strategies:SeedReplay"
FINGERPRINT = "py:tests.hostile_strategies:FingerprintReplay"


def _trials(out: Path, strategy: str, seeds: str, n: int = 3) -> list:
    run_leaderboard(
        out, tasks=["plane"], strategies=[strategy], trials=n, operations=[9], progress=False, seeds=seeds
    )
    return [r for r in load_records(out / "trials.jsonl") if r.strategy == strategy]


@pytest.mark.parametrize("strategy", [REPLAY, FINGERPRINT])
def test_a_replay_of_the_seed_rule_solves_public_trials_and_not_sealed_ones(tmp_path, strategy):
    public = _trials(tmp_path / "public", strategy, "public")
    assert all(r.success for r in public) and max(r.steps for r in public) < 60  # positive control
    sealed = _trials(tmp_path / "sealed", strategy, "sealed", n=6)
    # a replay of the wrong offset succeeds at most by luck (the two offsets within the capture of a push)
    assert sum(r.success and r.steps < 60 for r in sealed) <= 3
    assert all(r.seal for r in sealed) and not any(r.seal for r in public)


def test_sealed_seeds_depend_on_the_secret_and_the_strategy_seed_says_nothing_of_the_env():
    a, b = new_secret(), new_secret()
    assert env_seed("plane", 9, 10_000) == env_seed("plane", 9, 10_000, None)  # the public rule, unchanged
    assert len({env_seed("plane", 9, 10_000, s) for s in (None, a, b)}) == 3
    assert strategy_seed("plane", 9, 10_000) == 10_000  # public: the trial seed, as before
    assert strategy_seed("plane", 9, 10_000, a) not in (10_000, env_seed("plane", 9, 10_000, a))
    assert seal_id(a) != seal_id(b) and seal_id(None) == ""


def test_a_sealed_run_reveals_its_secret_only_once_complete_and_its_trials_reproduce(tmp_path):
    out = tmp_path / "run"
    board = run_leaderboard(
        out, tasks=["plane"], strategies=["grid"], trials=2, operations=[1], progress=False
    )
    settings = json.loads((out / "settings.json").read_text())
    assert settings["seeds"] == "sealed" and board["settings"]["seals"] == list(settings["seals"])
    (sid, hexed), secret = next(iter(settings["seals"].items())), None
    secret = bytes.fromhex(hexed)
    assert seal_id(secret) == sid
    assert not any(
        p.name.endswith(".secret") and p.read_text().strip() == hexed for p in state_folder().iterdir()
    )
    for r in load_records(out / "trials.jsonl"):  # reproduced trial by trial from the revealed secret
        again = run_trial(
            TrialKey(r.task, r.operation, r.strategy, r.seed), protocol_of_record(r), secret=secret
        )
        assert (again.success, again.steps, again.translation_error) == (
            r.success,
            r.steps,
            r.translation_error,
        )
    # more trials later: a new seal (the revealed one is spent), the old trials still count
    more = run_leaderboard(
        out, tasks=["plane"], strategies=["grid"], trials=3, operations=[1], progress=False
    )
    assert more["trials"] == 3 and len(more["settings"]["seals"]) == 2


def _unconfined_probe(queue):  # the positive control: the same attacks from a plain child of the runner
    queue.put(hostile.probe_attacks())


def test_the_strategys_process_can_reach_nothing_of_the_runner(tmp_path):
    run_leaderboard(tmp_path, tasks=["plane"], strategies=["grid"], trials=1, operations=[1], progress=False)
    Path(hostile.PROBE_TARGET).write_text(str(tmp_path))
    state_folder().mkdir(parents=True, exist_ok=True)
    pending = state_folder() / "probe-control.secret"
    pending.write_text("00" * 32)
    try:
        ctx = multiprocessing.get_context("spawn")
        queue = ctx.Queue()
        child = ctx.Process(target=_unconfined_probe, args=(queue,))
        child.start()
        unconfined = queue.get(timeout=60)
        child.join()
        # positive control: unconfined, every attack works (the child is the runner's own child, same uid)
        assert all(unconfined.values()), unconfined
        strategy = IsolatedStrategy("py:tests.hostile_strategies:Prober", 0)
        strategy.reset(np.zeros(OBS_SIZE, np.float32), {})
        bits = int(strategy.act(np.zeros(OBS_SIZE, np.float32), {})[0])
        boundary = strategy.boundary
        strategy.close()
    finally:
        pending.unlink(missing_ok=True)
        Path(hostile.PROBE_TARGET).unlink(missing_ok=True)
    worked = [a for i, a in enumerate(hostile.ATTACKS) if bits >> i & 1]
    if boundary["landlock_abi"] >= 6 or boundary["uid"] == 65534:
        assert worked == [], (worked, boundary)
    else:  # pragma: no cover - an older kernel: what the docs promise without Landlock's scopes
        assert "write_run_folder" not in worked and "read_pending_secret" not in worked, (worked, boundary)
    assert boundary["no_new_privs"] and boundary["limits"]["core"] == 0
    assert boundary["uid"] == 65534 or boundary["capabilities_dropped"]


def test_a_failing_strategy_fails_its_trials_and_the_run_goes_on(tmp_path):
    crash, hang = "py:tests.hostile_strategies:Crashing", "py:tests.hostile_strategies:Hanging"
    flood, die = "py:tests.hostile_strategies:Flooding", "py:tests.hostile_strategies:Dying"
    t0 = time.monotonic()
    board = run_leaderboard(
        tmp_path,
        tasks=["plane"],
        strategies=[crash, hang, flood, die, "grid"],
        trials=2,
        operations=[1],
        progress=False,
        trial_timeout=3.0,
    )
    assert time.monotonic() - t0 < 60  # the hang was cut at its cap, twice
    by = {}
    for r in load_records(tmp_path / "trials.jsonl"):
        by.setdefault(r.strategy, []).append(r)
    assert all("ZeroDivisionError: boom" in r.strategy_fault and not r.success for r in by[crash])
    assert all("wall-clock cap" in r.strategy_fault for r in by[hang])
    assert all("answered too much" in r.strategy_fault for r in by[flood])
    assert all("died" in r.strategy_fault for r in by[die])
    assert all(r.success and not r.strategy_fault for r in by["grid"])  # positive control: the run went on
    assert board["strategy_faults"] == {s: {"plane": 2} for s in (crash, die, flood, hang)}
    assert "**Strategy faults**: 8 trials" in (tmp_path / "leaderboard.md").read_text()
    with pytest.raises(StrategyError, match="ModuleNotFoundError"):  # cannot even be built: the run stops
        run_leaderboard(tmp_path / "x", tasks=["plane"], strategies=["py:no_such_module:X"], trials=1,
                        operations=[1], progress=False)  # fmt: skip


def test_no_state_carries_from_one_trial_to_the_next():
    counts = []
    for seed in range(3):
        strategy = IsolatedStrategy("py:tests.hostile_strategies:Counting", seed)
        strategy.reset(np.zeros(OBS_SIZE, np.float32), {})
        counts.append(strategy.act(np.zeros(OBS_SIZE, np.float32), {})[0])
        strategy.close()
    assert counts == [1.0, 1.0, 1.0]
    hostile.Counting.made = 0  # positive control: in one process the count grows
    assert [make_strategy("py:tests.hostile_strategies:Counting", s).act(None)[0] for s in range(3)] == [
        1,
        2,
        3,
    ]


def test_a_py_strategy_is_fingerprinted_by_its_source_and_changed_code_reruns(tmp_path, monkeypatch):
    package = tmp_path / "mine"
    package.mkdir()
    (package / "__init__.py").write_text("")
    (package / "strategy.py").write_text("from tests.hostile_strategies import Counting as Mine\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    before = source_fingerprint("mine.strategy")
    assert model_fingerprint("py:mine.strategy:Mine") == f"py-{before}" and before != "missing"
    (package / "helper.py").write_text("X = 1\n")  # any file of the package
    assert source_fingerprint("mine.strategy") != before
    assert source_fingerprint("no_such_package.x") == "missing"


def test_compact_waits_for_no_run_it_refuses_while_one_writes(tmp_path):
    from connector_envs.benchmark.store import exclusive
    from connector_envs.cli import main as cli

    run_leaderboard(tmp_path, tasks=["plane"], strategies=["grid"], trials=1, operations=[1], progress=False)
    with exclusive(tmp_path), pytest.raises(RuntimeError, match="another leaderboard run"):
        cli(["leaderboard", "--out", str(tmp_path), "--compact"])
    assert cli(["leaderboard", "--out", str(tmp_path), "--compact"]) == 0  # positive control: free, it runs


def test_a_forged_line_in_the_run_folder_is_rejected_and_reported(tmp_path):
    kw = {"tasks": ["plane"], "strategies": ["grid"], "trials": 2, "operations": [1], "progress": False}
    run_leaderboard(tmp_path, **kw)
    path = tmp_path / "trials.jsonl"
    lines = path.read_text().splitlines()
    forged = [json.loads(ln) | {"success": False, "seed": 10_002} for ln in lines[:1]]
    with path.open("a") as f:  # a strategy's forgery: well-formed, the predictable model_sha, no valid mac
        f.writelines(json.dumps(r) + "\n" for r in forged)
    with pytest.warns(UserWarning, match="1 lines rejected"):
        board = run_leaderboard(tmp_path, **{**kw, "trials": 3})
    assert board["settings"]["rejected"] == 1
    trial = next(r for r in load_records(path) if r.seed == 10_002)
    assert trial.success  # the runner's own record of that trial counts, not the forged failure
    assert "**Rejected lines**: 1 lines" in (tmp_path / "leaderboard.md").read_text()
    assert os.stat(tmp_path / ".records.key").st_mode & 0o077 == 0  # the key is the runner's alone


def test_a_start_that_is_already_unphysical_is_a_simulator_fault_not_a_failure(monkeypatch):
    import connector_envs.env as env_module
    from connector_envs.benchmark.trial_env import _ENVS

    key = TrialKey("plane", 1, "grid", 10_000)
    assert run_trial(key).sim_fault == ""  # positive control: a shipped start is physical
    real = env_module.detect_fault
    # what MuJoCo's own reset or a part placed inside another looks like at reset (detect_fault's first call
    # of an episode is the reset's: warnings_before 0 and no step yet)
    monkeypatch.setattr(
        env_module,
        "detect_fault",
        lambda m, d, i, before: "MuJoCo warning mjWARN_BADQACC" if d.time == 0 else real(m, d, i, before),
    )
    _ENVS.clear()
    record = run_trial(key)
    assert record.sim_fault == "MuJoCo warning mjWARN_BADQACC" and record.steps <= 1 and not record.success
    assert record.strategy_fault == ""
    _ENVS.clear()


def test_a_runner_killed_alone_leaves_no_worker_or_strategy_and_no_lock(tmp_path):
    import fcntl
    import signal
    import subprocess
    import sys

    from connector_envs.benchmark.store import exclusive

    out = tmp_path / "run"
    cmd = [sys.executable, "-m", "connector_envs", "leaderboard", "--tasks", "lego_figure", "--strategies", "hybrid",
           "--trials", "20", "--workers", "2", "--out", str(out)]  # fmt: skip
    runner = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and not (
        (out / "trials.jsonl").is_file() and (out / "trials.jsonl").stat().st_size
    ):
        assert runner.poll() is None, "the leaderboard stopped by itself"
        time.sleep(0.2)
    descendants = _descendants(runner.pid)
    assert len(descendants) >= 2  # the pool's workers (and their fork servers and strategies) are running
    runner.send_signal(signal.SIGKILL)  # the main process alone
    runner.wait()
    deadline = time.monotonic() + 20
    while time.monotonic() < deadline and any(_alive(p) for p in descendants):
        time.sleep(0.2)
    assert not [p for p in descendants if _alive(p)]  # none lives on
    with exclusive(out):  # and the lock died with the runner: a resume is not refused
        pass
    # positive control: a process that inherits a lock's descriptor and keeps it holds the lock
    with (tmp_path / ".lock").open("w") as f:
        fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
        child = os.fork()
        if child == 0:  # pragma: no cover - the child only sleeps
            time.sleep(5)
            os._exit(0)
    try:
        with pytest.raises(RuntimeError, match="another leaderboard run"), exclusive(tmp_path):
            pass
    finally:
        os.kill(child, signal.SIGKILL)
        os.waitpid(child, 0)


def _descendants(pid: int) -> list[int]:
    found, todo = [], [pid]
    while todo:
        p = todo.pop()
        for task in Path(f"/proc/{p}/task").glob("*"):
            try:
                kids = [int(k) for k in (task / "children").read_text().split()]
            except OSError:
                continue
            found += kids
            todo += kids
    return found


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


def test_no_shipped_start_is_a_fault_at_reset():
    """The reset-time fault check changes no honest trial: every operation's start, for the leaderboard's
    first 20 public seeds, is physical (all 100 x 53 checked when it was added: 0 faults)."""
    from connector_envs.env import AssemblyEnv
    from connector_envs.registry import TASKS
    from connector_envs.task import load_task

    faults = []
    for task in TASKS:
        for op in range(len(load_task(task).graph.operations())):
            env = AssemblyEnv(task, operation=op)
            for seed in range(10_000, 10_020):
                _, info = env.reset(seed=env_seed(task, op, seed))
                faults += [(task, op, seed, info["sim_fault"])] if info["sim_fault"] else []
    assert faults == []
