"""Scripted strategies and the leaderboard: grid order, no ground truth, hybrid vs grid, resumable runs."""

from __future__ import annotations

import json
import math
import shutil

import numpy as np
import pytest

from connector_envs.benchmark import (
    TrialKey,
    TrialRecord,
    aggregate,
    env_seed,
    load_records,
    markdown,
    operations_markdown,
    run_leaderboard,
    run_trial,
    wilson,
)
from connector_envs.benchmark.records import check_record
from connector_envs.benchmark.signing import KEY_FILE, folder_key, signed_line
from connector_envs.env import AssemblyEnv
from connector_envs.strategies import PUBLIC_INFO, STRATEGIES, HideGroundTruth, grid_waypoints


def test_grid_covers_the_square_in_s_order():
    pts = grid_waypoints()
    axis = np.round(np.arange(-5, 6, 2) * 1e-3, 9)
    assert len(pts) == 36
    assert {tuple(np.round(p, 9)) for p in pts} == {(x, y) for x in axis for y in axis}
    steps = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    np.testing.assert_allclose(steps, 0.002, atol=1e-12)  # S order: every move is one grid step
    for row in range(6):  # rows alternate direction
        xs = pts[row * 6 : row * 6 + 6, 0]
        assert np.all(np.diff(xs) > 0) if row % 2 == 0 else np.all(np.diff(xs) < 0)


def test_wrapper_hides_ground_truth():
    env = HideGroundTruth(AssemblyEnv("plane", operation=1))
    _, info = env.reset(seed=0)
    assert set(info) <= set(PUBLIC_INFO)
    assert "hidden_offset" not in info and "held_attachment_error" not in info
    _, _, _, _, info = env.step(np.zeros(6))
    assert set(info) <= set(PUBLIC_INFO)


class _Spy:
    """Wraps a strategy and records everything it is given."""

    def __init__(self, inner):
        self.inner, self.seen = inner, []
        self.name = inner.name

    def reset(self, obs, info):
        self.seen.append(dict(info))
        self.inner.reset(obs, info)

    def act(self, obs, info):
        self.seen.append(dict(info))
        return self.inner.act(obs, info)


@pytest.mark.parametrize("name", list(STRATEGIES))
def test_strategies_only_ever_see_public_info(name, monkeypatch):
    import connector_envs.benchmark.runner as runner

    spies = []

    def make(n, seed):
        spies.append(_Spy(STRATEGIES[n](seed=seed)))
        return spies[-1]

    monkeypatch.setattr(runner, "make_strategy", make)
    record = run_trial(TrialKey("plane", 0, name, 0), isolate=False)  # in-process: the spy is the strategy
    assert record.steps > 0
    # the spy must have watched every step (an isolated run never called it: all() over nothing passed)
    assert len(spies) == 1 and len(spies[0].seen) == record.steps + 1  # reset's info, then each step's
    assert all(set(seen) <= set(PUBLIC_INFO) for seen in spies[0].seen)


def test_hybrid_finds_the_planes_landing_gear_tenon_more_often_than_grid():
    # the paper-level operation where the two differ most (committed full protocol: 0.95 vs 0.75); on
    # tuning seeds 0-29 the Hybrid succeeds 29 times, the Grid 23
    seeds = range(30)
    wins = {
        n: sum(run_trial(TrialKey("plane", 11, n, s), isolate=False).success for s in seeds)
        for n in ("grid", "hybrid")
    }
    assert wins["grid"] > 0  # the search does find the mortise
    assert wins["hybrid"] >= wins["grid"] + 4


def test_interrupted_leaderboard_resumes_to_the_same_trials(tmp_path):
    kw = {
        "tasks": ["lego_figure"],
        "strategies": ["random", "grid"],
        "trials": 1,
        "workers": 1,
        "progress": False,
        "seeds": "public",  # two folders give the same trials only under the public seed rule
    }
    full = run_leaderboard(tmp_path / "full", **kw)
    part = tmp_path / "part"
    part.mkdir()
    shutil.copy(tmp_path / "full" / KEY_FILE, part / KEY_FILE)  # the lines stay the runner's
    lines = (tmp_path / "full" / "trials.jsonl").read_text().splitlines()
    # an interruption: half the trials written, the last line cut in the middle
    (part / "trials.jsonl").write_text("\n".join(lines[:7]) + "\n" + lines[7][:25])
    resumed = run_leaderboard(part, **kw)

    def essence(path):
        return sorted(
            (r.task, r.operation, r.strategy, r.seed, r.success, r.steps, round(r.translation_error, 12))
            for r in load_records(path)
        )

    assert essence(part / "trials.jsonl") == essence(tmp_path / "full" / "trials.jsonl")
    assert len(load_records(part / "trials.jsonl")) == len(lines)  # nothing duplicated
    assert resumed["tasks"] == full["tasks"]
    for name in ("leaderboard.json", "leaderboard.csv", "leaderboard.md", "leaderboard.png"):
        assert (part / name).stat().st_size > 0
    assert json.loads((part / "leaderboard.json").read_text())["trials"] == len(lines)
    # report-only on a partial file runs nothing and says how much is missing
    partial = tmp_path / "partial"
    partial.mkdir()
    shutil.copy(tmp_path / "full" / KEY_FILE, partial / KEY_FILE)
    (partial / "trials.jsonl").write_text("\n".join(lines[:5]) + "\n")
    board = run_leaderboard(partial, report_only=True, **kw)
    assert board["trials"] == 5 and board["settings"]["missing"] == len(lines) - 5
    assert len(load_records(partial / "trials.jsonl")) == 5
    assert f"**Incomplete**: {len(lines) - 5} trials" in (partial / "leaderboard.md").read_text()


def _record_line(i: int, key: bytes | None, **changes) -> str:
    fields = {
        "task": "plane", "operation": 0, "operation_type": "mortise_tenon", "strategy": "grid", "seed": i,
        "success": True, "fastened": True, "translation_error": 1e-4, "rotation_error": 1e-3, "steps": 50,
        "wall_time": 0.1, "perturbation": 0.003,
    }  # fmt: skip
    return json.dumps({**fields, **changes}) if key is None else signed_line({**fields, **changes}, key)


def test_the_store_counts_each_trial_once_and_survives_bad_lines(tmp_path):
    path = tmp_path / "trials.jsonl"
    key = folder_key(path, create=True)
    lines = [
        _record_line(0, key),
        _record_line(0, key),  # the same trial twice (two runs, a copied line): counts once
        _record_line(1, key, success="yes"),  # a wrong-typed value: skipped, not a crash
        _record_line(2, key, steps=True),  # a bool is not a step count
        _record_line(3, key, written_by="a newer version"),  # an unknown field: kept
        '{"task": "plane", "oper',  # cut short
        _record_line(5, None),  # well-formed but not signed by this folder's runner: never counted
        _record_line(6, key, steps=10**30),  # signed, but out of range
        _record_line(7, key, translation_error=float("nan")),  # NaN error of a trial without a fault
        '{"seed": ' + "9" * 5000 + "}",  # an integer Python refuses to parse
    ]
    path.write_bytes(
        ("\n".join(lines) + "\n").encode() + b"\xff\xfe not utf-8\n" + _record_line(4, key).encode()
    )
    records = load_records(path)
    assert sorted(r.seed for r in records) == [0, 3, 4]
    assert aggregate(records)["trials"] == 3
    assert 0 not in [r.steps for r in records] and all(math.isfinite(r.translation_error) for r in records)
    problems: list[str] = []
    load_records(path, problems)
    assert "line 7: not signed by this folder's runner (no valid mac)" in problems
    assert any(p.startswith("line 8: steps") for p in problems)
    assert any(p.startswith("line 9: translation_error nan") for p in problems)
    assert "line 10: not JSON (cut short, or not UTF-8)" in problems
    from connector_envs.benchmark.store import repair

    with pytest.warns(UserWarning, match="8 lines are not trial records") as caught:
        assert sorted(r.seed for r in repair(path)) == [0, 3, 4]
    said = str(caught[0].message)  # each named with its line and why (its trial runs again)
    assert "line 3: field 'success' is 'yes', not a bool" in said and "line 4: field 'steps'" in said
    assert "line 6: not JSON" in said
    # positive control: the unsigned line is a good record under the key it would need
    assert check_record(_record_line(5, key), key)[0] is not None
    text = path.read_text()  # the torn and non-UTF-8 lines are gone, the unknown field is not
    assert "a newer version" in text and "not utf-8" not in text and text.endswith("\n")


def test_a_second_run_into_the_same_folder_is_refused(tmp_path):
    from connector_envs.benchmark.store import exclusive

    kw = {"tasks": ["lego_figure"], "strategies": ["grid"], "trials": 1, "operations": [4], "progress": False}
    with exclusive(tmp_path), pytest.raises(RuntimeError, match="another leaderboard run"):
        run_leaderboard(tmp_path, **kw)
    assert not (tmp_path / "trials.jsonl").exists() or not load_records(tmp_path / "trials.jsonl")
    assert run_leaderboard(tmp_path, **kw)["trials"] == 1  # positive control: free again, it runs


def test_report_only_on_an_empty_folder_is_an_error(tmp_path):
    with pytest.raises(FileNotFoundError, match="nothing to report"):
        run_leaderboard(tmp_path / "empty", report_only=True, tasks=["plane"], progress=False)


def test_reused_records_are_copied_not_run_again(tmp_path):
    # public seeds: a sealed run's trials are another draw, so a sealed run reuses nothing (tested below)
    kw = {"tasks": ["lego_figure"], "trials": 2, "operations": [4], "progress": False, "seeds": "public"}
    run_leaderboard(tmp_path / "earlier", strategies=["grid"], **kw)
    earlier = tmp_path / "earlier" / "trials.jsonl"
    board = run_leaderboard(tmp_path / "now", strategies=["grid", "random"], reuse=[earlier], **kw)
    records = load_records(tmp_path / "now" / "trials.jsonl")
    assert board["settings"]["reused"] == 2 and len(records) == 4
    # identical down to the wall time: copied, not rerun; the new strategy ran
    assert [r for r in records if r.strategy == "grid"] == load_records(earlier)
    assert sorted(r.seed for r in records if r.strategy == "random") == [10_000, 10_001]
    # another perturbation is another trial: nothing to reuse
    other = run_leaderboard(
        tmp_path / "other", strategies=["grid"], reuse=[earlier], perturbation=0.001, **kw
    )
    assert other["settings"]["reused"] == 0
    with pytest.raises(FileNotFoundError, match="no trial records to reuse"):
        run_leaderboard(tmp_path / "bad", strategies=["grid"], reuse=[tmp_path / "absent.jsonl"], **kw)
    assert not (tmp_path / "bad").exists()
    sealed = run_leaderboard(
        tmp_path / "sealed", strategies=["grid"], reuse=[earlier], **{**kw, "seeds": "sealed"}
    )
    assert sealed["settings"]["reused"] == 0 and sealed["trials"] == 2  # public trials are not its trials
    # --reuse accepts only records it can verify: a forged line in the source folder is not copied
    forged = tmp_path / "forged"
    forged.mkdir()
    shutil.copy(tmp_path / "earlier" / KEY_FILE, forged / KEY_FILE)
    good = earlier.read_text().splitlines()
    tampered = json.loads(good[0]) | {"success": not json.loads(good[0])["success"]}
    (forged / "trials.jsonl").write_text(json.dumps(tampered) + "\n" + good[1] + "\n")
    again = run_leaderboard(tmp_path / "again", strategies=["grid"], reuse=[forged / "trials.jsonl"], **kw)
    assert again["settings"]["reused"] == 1  # the intact line only; the tampered trial ran again


def test_worker_processes_give_the_same_records_as_one_worker(tmp_path):
    kw = {
        "tasks": ["lego_figure"],
        "strategies": ["hybrid"],
        "trials": 1,
        "progress": False,
        "seeds": "public",
    }
    run_leaderboard(tmp_path / "one", workers=1, **kw)
    run_leaderboard(tmp_path / "two", workers=2, **kw)

    def essence(path):
        return sorted((r.operation, r.seed, r.success, r.steps) for r in load_records(path / "trials.jsonl"))

    assert essence(tmp_path / "one") == essence(tmp_path / "two")


def test_bad_leaderboard_arguments(tmp_path):
    with pytest.raises(KeyError, match="valid tasks: chair"):
        run_leaderboard(tmp_path, tasks=["table"])
    with pytest.raises(KeyError, match="valid: random, grid, hybrid, spiral, policy:PATH"):
        run_leaderboard(tmp_path, strategies=["magic"])
    with pytest.raises(FileNotFoundError, match="no saved model"):
        run_leaderboard(tmp_path, strategies=["grid", f"policy:{tmp_path}/absent.zip"])
    assert not (tmp_path / "trials.jsonl").exists()  # nothing ran, nothing written


def test_ray_backend_gives_the_same_records_as_the_local_one(tmp_path):
    ray = pytest.importorskip("ray")
    kw = {"tasks": ["plane"], "strategies": ["grid"], "trials": 1, "progress": False, "seeds": "public"}
    try:
        run_leaderboard(tmp_path / "ray", workers=2, backend="ray", **kw)
    finally:
        ray.shutdown()
    run_leaderboard(tmp_path / "local", workers=1, **kw)

    def essence(path):
        return sorted(
            (r.operation, r.seed, r.success, r.steps, round(r.translation_error, 12))
            for r in load_records(path / "trials.jsonl")
        )

    assert essence(tmp_path / "ray") == essence(tmp_path / "local")
    assert len(essence(tmp_path / "ray")) == 12


def test_every_trial_draws_its_own_offset():
    seeds = {env_seed(t, op, 10_000) for t in ("chair", "plane") for op in range(5)}
    assert len(seeds) == 10 and env_seed("plane", 1, 10_000) == env_seed("plane", 1, 10_000)
    offsets = []
    for op in (0, 1):  # the same trial seed on two operations of a task: two different offsets
        env = AssemblyEnv("plane", operation=op)
        _, info = env.reset(seed=env_seed("plane", op, 10_000))
        offsets.append(info["hidden_offset"])
    assert not np.allclose(offsets[0], offsets[1])


def test_simulator_faults_count_neither_as_success_nor_as_failure():
    def rec(i, ok, fault=""):
        return TrialRecord(
            task="plane",
            operation=0,
            operation_type="dowel",
            strategy="grid",
            seed=i,
            success=ok,
            fastened=ok,
            translation_error=0.0,
            rotation_error=0.0,
            steps=10,
            wall_time=0.1,
            perturbation=0.003,
            sim_fault=fault,
        )

    clean = [rec(i, i < 6) for i in range(8)]  # 6 of 8
    board = aggregate(
        [*clean, rec(8, False, "body dw1 moves at 8.00 m/s"), rec(9, False, "non-finite state")]
    )
    assert board["tasks"]["grid"]["plane"] == pytest.approx(0.75)  # the two faults are not failures
    assert board["trials"] == 8 and board["sim_faults"] == {"grid": {"plane": 2}}
    assert "2 trials ended in a simulator fault" in markdown(board)
    assert "No trial ended in a simulator fault" in markdown(aggregate(clean))  # positive control
    # records written before the field existed load as valid trials
    old = {k: v for k, v in vars(rec(0, True)).items() if k != "sim_fault"}
    assert TrialRecord(**old).sim_fault == ""


def test_aggregate_task_means_and_wilson_intervals():
    """Two plane operations, 10 trials each: 7/10 and 10/10 -> task mean 0.85, and the task's interval is
    the Wilson interval of 17 of 20 independent trials; an operation at 3/3 or 1/1 still has a width."""

    def rec(op, i, ok):
        return TrialRecord(
            task="plane",
            operation=op,
            operation_type="dowel",
            strategy="grid",
            seed=i,
            success=ok,
            fastened=ok,
            translation_error=0.0,
            rotation_error=0.0,
            steps=10,
            wall_time=0.1,
            perturbation=0.003,
        )

    records = [rec(0, i, i < 7) for i in range(10)] + [rec(1, i, True) for i in range(10)]
    board = aggregate(records)
    assert board["tasks"]["grid"]["plane"] == pytest.approx(0.85)
    low, high = board["tasks_ci95"]["grid"]["plane"]
    assert low == pytest.approx(0.6396, abs=1e-4) and high == pytest.approx(0.9476, abs=1e-4)
    assert "0.850 [0.64, 0.95]" in markdown(board)
    assert wilson([True] * 3) == pytest.approx([0.4385, 1.0], abs=1e-4)
    assert wilson([True]) == pytest.approx([0.2065, 1.0], abs=1e-4)
    assert board["operations"][0]["ci95"] == pytest.approx(wilson([True] * 7 + [False] * 3))
    table = operations_markdown(board).splitlines()
    assert table[0] == "| task | operation | type | grid |" and table[2:] == [
        "| Plane | 0 | dowel | 0.70 |",
        "| Plane | 1 | dowel | 1.00 |",
    ]


def test_a_leaderboard_folder_remembers_its_settings(tmp_path, capsys):
    from connector_envs.cli import main as cli

    out = tmp_path / "lb"
    base = ["leaderboard", "--out", str(out), "--workers", "1", "--in-process"]
    assert cli([*base, "--tasks", "plane", "--strategies", "grid", "--trials", "1", "--seed", "0"]) == 0
    saved = json.loads((out / "settings.json").read_text())
    assert saved["trials"] == 1 and saved["tasks"] == ["plane"] and saved["seed"] == 0
    before = (out / "leaderboard.md").read_text()
    assert cli([*base, "--report-only"]) == 0  # the folder's own settings: complete, the same tables
    board = json.loads((out / "leaderboard.json").read_text())
    assert board["settings"]["missing"] == 0 and board["settings"]["trials"] == 1
    assert (out / "leaderboard.md").read_text() == before
    # positive control: asking for more trials than the folder has says how many are missing
    assert cli([*base, "--report-only", "--trials", "2"]) == 0
    assert json.loads((out / "leaderboard.json").read_text())["settings"]["missing"] == 12


def test_records_of_another_simulation_or_strategy_version_are_rerun_not_counted(tmp_path):
    from connector_envs.benchmark.records import model_fingerprint, simulation_version

    current = model_fingerprint("grid")
    kw = {"tasks": ["lego_figure"], "strategies": ["grid"], "trials": 2, "operations": [4], "progress": False}
    run_leaderboard(tmp_path, **kw)
    path = tmp_path / "trials.jsonl"
    fresh = [json.loads(line) for line in path.read_text().splitlines()]
    version = simulation_version("lego_figure", fresh[0]["operation_type"])
    assert all(r["sim_version"] == version and r["model_sha"] == current for r in fresh)
    stale = [
        {**fresh[0], "sim_version": version - 1, "success": not fresh[0]["success"]},
        {**fresh[1], "model_sha": "scripted-2", "success": not fresh[1]["success"]},  # Grid's version 2
    ]
    key = folder_key(path)
    path.write_text("".join(signed_line(r, key) + "\n" for r in stale))
    board = run_leaderboard(tmp_path, **kw)  # both rerun: the stale outcomes are not counted
    assert board["trials"] == 2
    counted = [r for r in load_records(path) if r.sim_version == version and r.model_sha == current]
    assert sorted((r.seed, r.success) for r in counted) == sorted((r["seed"], r["success"]) for r in fresh)
    assert len(load_records(path)) == 4  # the stale lines are kept, not counted
    # positive control: current records are reused, nothing reruns
    before = path.read_text()
    run_leaderboard(tmp_path, **kw)
    assert path.read_text() == before


def test_a_screw_change_reruns_screw_trials_only():
    from connector_envs.benchmark.records import SIMULATION_VERSION, simulation_version

    # version 3 changed screw fastening alone: what fastens a screw is version 3, the rest still version 2
    assert simulation_version("shoe_shelf", "screw") == SIMULATION_VERSION == 3
    assert simulation_version("chair", "assembly") == 3  # the whole chair fastens screws
    assert simulation_version("chair", "dowel") == simulation_version("shoe_shelf", "mortise_tenon") == 2
    assert simulation_version("plane", "assembly") == simulation_version("lego_figure", "assembly") == 2


@pytest.mark.parametrize("robot", ["floating", "panda"])
def test_the_servo_the_strategies_assume_is_the_one_simulated(robot):
    from connector_envs.arm import MissingArmModel
    from connector_envs.contract import SERVO_LAG, SERVO_STIFFNESS

    try:
        env = AssemblyEnv("plane", operation=0, robot=robot)
    except MissingArmModel:
        pytest.skip("needs the arm extra (gymnasium-robotics)")
    m = env.model
    names = [m.actuator(i).name for i in range(m.nu)]
    # the three translation servos: the floating gripper's x, y, z joints; the arm's task-space rows 0-2
    ends = ("/x", "/y", "/z") if robot == "floating" else ("/task0", "/task1", "/task2")
    servos = [i for i, n in enumerate(names) if n.endswith(ends)]
    assert len(servos) == 3, names
    assert np.all(m.actuator_gainprm[servos, 0] == SERVO_STIFFNESS)  # what the searches' push rule assumes
    assert env.gripper.config.lag_translation == SERVO_LAG
