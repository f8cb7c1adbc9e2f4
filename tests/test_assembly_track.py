"""The assembly track: each task's whole assembly as one episode, an independent hidden offset per operation,
the actual poses of earlier fastenings carried forward; trials, records, resume and report through the
public API and the CLI."""

from __future__ import annotations

import json

import numpy as np
import pytest

from connector_envs.benchmark import run_leaderboard
from connector_envs.benchmark.records import ASSEMBLY, check_record, load_records
from connector_envs.benchmark.runner import trial_keys
from connector_envs.benchmark.seeds import env_seed
from connector_envs.benchmark.signing import folder_key, signed_line
from connector_envs.env import AssemblyEnv
from connector_envs.protocol import PROTOCOLS
from connector_envs.registry import TASKS
from connector_envs.strategies import EachOperation, HideGroundTruth, Oracle, run_episode
from connector_envs.welds import body_pose, pose_error


def test_the_tracks_trials_are_one_per_task_strategy_and_seed():
    keys = trial_keys(["plane", "lego_figure"], ["grid", "spiral"], 3, 10_000, track="assembly")
    assert len(keys) == 2 * 2 * 3 and {k.operation for k in keys} == {ASSEMBLY}
    per_operation = trial_keys(["plane"], ["grid"], 1, 10_000)
    assert len(per_operation) == 12 and ASSEMBLY not in {k.operation for k in per_operation}
    with pytest.raises(ValueError, match="takes no operations"):
        trial_keys(["plane"], ["grid"], 1, 10_000, [0], track="assembly")
    with pytest.raises(ValueError, match="operations, assembly"):
        trial_keys(["plane"], ["grid"], 1, 10_000, track="whole")


def test_an_assembly_trials_seed_is_its_own():
    seeds = {env_seed("plane", op, 10_000) for op in (ASSEMBLY, 0, 1, 11)}
    assert len(seeds) == 4  # the assembly's reset seed is none of its operations'
    assert env_seed("plane", ASSEMBLY, 10_000) == env_seed("plane", ASSEMBLY, 10_000)
    assert env_seed("plane", ASSEMBLY, 10_000, b"s" * 32) != env_seed("plane", ASSEMBLY, 10_000)


class _Recording:
    """Counts its resets and the operations it was reset at."""

    def __init__(self, strategy):
        self.strategy, self.resets = strategy, []

    def reset(self, obs, info):
        self.resets.append(info["operation"])
        self.strategy.reset(obs, info)

    def act(self, obs, info):
        return self.strategy.act(obs, info)


def test_each_operation_meets_a_freshly_reset_strategy_with_its_own_brief():
    env = AssemblyEnv("lego_figure")
    inner = _Recording(Oracle())
    briefs = []

    class Brief(EachOperation):
        def reset(self, obs, info):
            briefs.append((info["operation"], info["operation_type"], info["step_budget"]))
            super().reset(obs, info)

    _, info = run_episode(env, Brief(inner), seed=4)
    ops = env.task.graph.operations()
    assert inner.resets == list(range(len(ops)))  # once per operation, at its first observation
    assert env.operations_completed() == len(ops) and all(info["operation_success"].values())
    # each operation's brief is its own (the info of the step that ended the one before already says it)
    assert [(o, t) for o, t, _ in briefs] == [(op.index, op.type) for op in ops]
    # positive control: without the adapter the strategy is reset once, at the episode's start
    plain = _Recording(Oracle())
    run_episode(env, plain, seed=4)
    assert plain.resets == [0]


def test_every_operation_has_its_own_hidden_offset_and_earlier_errors_are_carried():
    env = AssemblyEnv("lego_figure")
    oracle = Oracle()
    obs, info = env.reset(seed=7)
    offsets, first = [env.ground_truth().hidden_offset.copy()], env.ground_truth()
    ended = None
    for _ in range(2000):
        obs, _, terminated, truncated, info = env.step(oracle.act(obs, info))
        if info["operation"] == 1 and ended is None:  # the step that ended operation 0
            ended = (info["translation_error"], info["rotation_error"])
            offsets.append(env.ground_truth().hidden_offset.copy())
            held = body_pose(env.data, env.index.bodies[first.held_body])
            ref = body_pose(env.data, env.index.bodies[first.reference_body])
            design = env._design
            relative = ref.inverse().compose(held)
            designed = design[first.reference_body].inverse().compose(design[first.held_body])
            carried = pose_error(relative, designed, env._plan(0).axisymmetric)
        if terminated or truncated:
            break
    assert ended is not None
    assert np.abs(offsets[0] - offsets[1]).max() > 1e-5  # independent draws
    assert np.abs(offsets[1]).max() <= env.perturbation
    # operation 0's part sits where it was really fastened, relative to its reference: the error it ended
    # with, not the designed pose (a positive control: the error is not zero)
    rot, trans = carried
    assert trans == pytest.approx(ended[0], abs=2e-5) and trans > 1e-6
    assert rot == pytest.approx(ended[1], abs=2e-4)


def test_a_tracks_run_records_resumes_and_reports(tmp_path):
    out = tmp_path / "assembly"
    kw = {"tasks": ["lego_figure"], "strategies": ["grid"], "trials": 2, "seeds": "public", "progress": False}
    board = run_leaderboard(out, track="assembly", **kw)
    records = load_records(out / "trials.jsonl")
    assert len(records) == 2 and all(
        r.operation == ASSEMBLY and r.operation_type == "assembly" for r in records
    )
    n_ops = len(AssemblyEnv("lego_figure").task.graph.operations())
    for r in records:
        assert 0 <= r.completed <= n_ops and r.success == (r.completed == n_ops) and not r.sim_fault
    (row,) = board["rows"]
    assert row["trials"] == 2 and row["operations"] == n_ops
    assert row["completed"] == pytest.approx(np.mean([r.completed for r in records]))
    assert board["settings"]["track"] == "assembly"
    assert {p.name for p in out.iterdir()} >= {
        "assembly.json",
        "assembly.md",
        "assembly.png",
        "settings.json",
    }
    assert "operations completed in order" in (out / "assembly.md").read_text()
    assert json.loads((out / "settings.json").read_text())["track"] == "assembly"
    # resumed: nothing runs again, the same table
    again = run_leaderboard(out, track="assembly", **kw)
    assert len(load_records(out / "trials.jsonl")) == 2 and again["rows"] == board["rows"]
    # the same seeds rerun in-process give the same records (deterministic per seed)
    other = run_leaderboard(tmp_path / "in-process", track="assembly", isolate=False, **kw)
    assert [(r["completed"], r["steps"]) for r in other["rows"]] == [(row["completed"], row["steps"])]


def test_a_record_of_the_track_is_checked_like_any_other(tmp_path):
    path = tmp_path / "trials.jsonl"
    key = folder_key(path, create=True)
    good = {
        "task": "plane",
        "operation": ASSEMBLY,
        "operation_type": "assembly",
        "strategy": "grid",
        "seed": 10_000,
        "success": True,
        "fastened": True,
        "translation_error": 1e-4,
        "rotation_error": 1e-3,
        "steps": 900,
        "wall_time": 3.0,
        "perturbation": 0.003,
        "completed": 12,
    }
    assert check_record(signed_line(good, key), key)[0] is not None  # positive control
    for change, words in [
        ({"completed": 10**6}, "completed"),
        ({"completed": -1}, "completed"),
        ({"operation": 3}, "neither an operation's trial nor the assembly's"),
        ({"operation": -2, "completed": -1}, "neither"),
    ]:
        record, why = check_record(signed_line({**good, **change}, key), key)
        assert record is None and words in why, change


@pytest.mark.slow
@pytest.mark.parametrize("level", list(PROTOCOLS))
@pytest.mark.parametrize("task", TASKS)
def test_the_oracle_completes_every_whole_assembly_at_every_level(task, level):
    """Validity of the track: the ground truth assembles every task whole (every operation, in order, each
    with its own offset, errors carried), with no simulator fault; a blind push does not."""
    from connector_envs.strategies import BelievedTarget

    env = AssemblyEnv(task, protocol=level)
    n = len(env.task.graph.operations())
    for seed in range(2):
        run_episode(env, EachOperation(Oracle()), seed=seed)
        assert env.operations_completed() == n and not env.outcome().sim_fault, (task, level, seed)
    run_episode(HideGroundTruth(env), EachOperation(BelievedTarget()), seed=0)
    assert env.operations_completed() < n  # the positive control: the hidden offsets must be found
