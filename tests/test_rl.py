"""RL baselines: a short training run that saves, reloads and evaluates; deterministic evaluation;
clear configuration errors; the policy inputs (time feature, residual base) are the same in training and
evaluation, and a zero residual is exactly its base strategy."""

from __future__ import annotations

import pytest

pytest.importorskip("stable_baselines3")

import csv

import numpy as np
import yaml

from connector_envs.benchmark import TrialKey, env_seed, load_records, run_leaderboard, run_trial
from connector_envs.env import AssemblyEnv
from connector_envs.protocol import PAPER
from connector_envs.rl.inputs import PolicyInputWrapper
from connector_envs.rl.train import ConfigError, load_hyperparams, make_vec_env, train
from connector_envs.strategies.learned import PolicyInputs, TrainedPolicy


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    out = tmp_path_factory.mktemp("ppo")
    path = train(
        "Connector/Plane-v0", 0, "ppo", steps=2048, seed=0, out=out, eval_freq=1024, n_eval=1, progress=False
    )
    return path


def test_short_training_saves_everything(trained):
    out = trained.parent
    for name in ("model.zip", "vecnormalize.npz", "progress.csv", "learning_curve.png", "config.yml"):
        assert (out / name).stat().st_size > 0, name
    assert not list(out.rglob("*.pkl"))  # no pickles left: every statistics file is .npz
    assert list((out / "checkpoints").glob("model_*.zip"))
    header = (out / "progress.csv").read_text().splitlines()[0]
    assert "time/total_timesteps" in header and "train/perturbation" in header  # the curriculum ran


def test_a_checkpoint_reloads_with_its_own_statistics_and_the_runs_inputs(trained):
    """An intermediate checkpoint is a policy too: it finds the observation statistics saved with it (not
    the final ones) and the run's config.yml one folder up."""
    checkpoint = sorted((trained.parent / "checkpoints").glob("model_*_steps.zip"))[0]
    policy, final = TrainedPolicy(checkpoint), TrainedPolicy(trained)
    assert policy.inputs == final.inputs and policy.inputs.time_feature  # from the run's config.yml
    assert policy.stats is not None and policy.stats.count < final.stats.count  # statistics of fewer steps
    env = AssemblyEnv("plane", operation=0)
    obs, info = env.reset(seed=10_000)
    policy.reset(obs, info)
    assert env.action_space.contains(policy.act(obs).astype(np.float32))
    best = TrainedPolicy(trained.parent / "best_model.zip")  # the callback's pick, with its own statistics
    assert (trained.parent / "best_model_vecnormalize.npz").exists()
    assert best.stats is not None and best.stats.count < final.stats.count


def test_a_model_without_its_observation_statistics_is_refused(trained, tmp_path):
    """A network trained on normalised observations acts wrongly on raw ones: a checkpoint whose statistics
    are not beside it is refused, not run unnormalised."""
    import shutil

    checkpoint = sorted((trained.parent / "checkpoints").glob("model_*_steps.zip"))[0]
    run = tmp_path / "run"
    (run / "checkpoints").mkdir(parents=True)
    shutil.copy(trained.parent / "config.yml", run)
    shutil.copy(checkpoint, run / "checkpoints")
    with pytest.raises(FileNotFoundError, match=r"normalised observations.*model_vecnormalize_"):
        TrainedPolicy(run / "checkpoints" / checkpoint.name)
    stats = checkpoint.with_name(checkpoint.name.replace("model_", "model_vecnormalize_")).with_suffix(".npz")
    shutil.copy(stats, run / "checkpoints")  # positive control: with its statistics it loads
    assert TrainedPolicy(run / "checkpoints" / checkpoint.name).stats is not None


def test_every_committed_model_loads_with_its_statistics():
    from pathlib import Path

    models = sorted(Path("baselines/rl").glob("*/model.zip")) + sorted(
        Path("baselines/rl").glob("*/checkpoints/model_*_steps.zip")
    )
    models += sorted(Path("baselines/rl").glob("*/best_model.zip"))
    assert len(models) >= 20
    for model in models:
        assert TrainedPolicy(model).stats is not None, model


def test_saved_policy_reloads_and_evaluates_deterministically(trained, tmp_path):
    policy = TrainedPolicy(trained)
    assert policy.stats is not None  # observation statistics came along
    kw = {
        "tasks": ["plane"],
        "strategies": [f"policy:{trained}"],
        "trials": 2,
        "operations": [0],
        "progress": False,
        "seeds": "public",  # two runs give the same trials only under the public seed rule
    }
    run_leaderboard(tmp_path / "a", **kw)
    run_leaderboard(tmp_path / "b", **kw)

    def essence(p):
        return [(r.seed, r.success, r.steps, r.translation_error) for r in load_records(p / "trials.jsonl")]

    assert essence(tmp_path / "a") == essence(tmp_path / "b")
    assert len(essence(tmp_path / "a")) == 2


def test_evaluate_compares_the_policy_with_each_strategy_trial_by_trial(trained, tmp_path, capsys):
    import json

    from connector_envs.cli import main

    out = tmp_path / "ev"
    args = ["evaluate", "--policy", str(trained), "--env", "Connector/Plane-v0", "--operation", "0"]
    assert (
        main([*args, "--trials", "3", "--compare", "grid", "random", "--out", str(out), "--in-process"]) == 0
    )
    printed = capsys.readouterr().out
    assert "McNemar p" in printed and printed.count(f"| policy:{trained} |") == 2
    rows = json.loads((out / "paired.json").read_text())
    records = load_records(out / "trials.jsonl")
    for row in rows:  # the counts are the records', paired by seed
        wins = {r.seed: r.success for r in records if r.strategy == row["b"]}
        mine = {r.seed: r.success for r in records if r.strategy == row["a"]}
        assert row["pairs"] == 3 and row["b_successes"] == sum(wins.values())
        assert row["only_a"] == sum(mine[s] and not wins[s] for s in wins)


def test_evaluate_checks_the_policy_against_the_env_and_names_its_folder(
    trained, tmp_path, capsys, monkeypatch
):
    from connector_envs.cli import main

    monkeypatch.chdir(tmp_path)
    # trained on plane op 0: chair op 9 (and plane op 1) are refused, naming what it was trained on
    for env, op in (("chair", "9"), ("Connector/Plane-v0", "1")):
        assert main(["evaluate", "--policy", str(trained), "--env", env, "--operation", op]) == 2
        err = capsys.readouterr().err
        assert "trained on Connector/Plane-v0 operation 0" in err and "--allow-mismatch" in err
    assert not (tmp_path / "out").exists()  # nothing ran
    # positive control: the right env and operation run, into a folder named after the run
    args = ["evaluate", "--policy", str(trained), "--env", "plane", "--operation", "0", "--trials", "1"]
    assert main([*args, "--compare", "--in-process"]) == 0
    out = tmp_path / "out" / "evaluate" / trained.parent.name / "plane-op0"
    assert (out / "trials.jsonl").is_file()
    assert f"wrote {out.relative_to(tmp_path)}/" in capsys.readouterr().out
    # --video: a GIF of the protocol's first trial, which ends as that trial's record says
    assert main([*args, "--compare", "--in-process", "--video"]) == 0
    printed = capsys.readouterr().out
    record = next(r for r in load_records(out / "trials.jsonl") if r.seed == 10000)
    assert f"the first trial: {'success' if record.success else 'failure'}" in printed
    from PIL import Image

    with Image.open(out / "video.gif") as gif:
        # the whole trial: the reset's frame and one a step; the picture and the force trace beside it
        assert gif.n_frames == record.steps + 1 and gif.size == (480 + int(0.8 * 360), 360)


def test_a_retrained_model_at_the_same_path_is_rerun(trained, tmp_path):
    import shutil

    run = tmp_path / "run"
    shutil.copytree(trained.parent, run)
    model = run / "model.zip"
    kw = {"tasks": ["plane"], "strategies": [f"policy:{model}"], "trials": 2, "operations": [0]}
    run_leaderboard(tmp_path / "out", progress=False, **kw)
    first = load_records(tmp_path / "out" / "trials.jsonl")
    assert len(first) == 2 and all(r.model_sha for r in first)
    again = run_leaderboard(tmp_path / "out", progress=False, **kw)  # positive control: same model, resumed
    assert again["trials"] == 2 and len(load_records(tmp_path / "out" / "trials.jsonl")) == 2
    checkpoint = sorted((run / "checkpoints").glob("model_*_steps.zip"))[0]
    shutil.copy(checkpoint, model)  # "retrained": another model at the same path
    board = run_leaderboard(tmp_path / "out", progress=False, **kw)
    records = load_records(tmp_path / "out" / "trials.jsonl")
    assert len(records) == 4 and len({r.model_sha for r in records}) == 2  # rerun, not taken from the old
    assert board["trials"] == 2  # and only the new model's records are counted


def test_configuration_errors_are_clear(tmp_path):
    with pytest.raises(ConfigError, match="valid: ppo, sac"):
        load_hyperparams("dqn", "Connector/Plane-v0")
    bad = tmp_path / "bad.yml"
    bad.write_text("ppo:\n  default:\n    n_step: 128\n")
    with pytest.raises(ConfigError, match=r"unknown ppo hyperparameters \['n_step'\]; valid: .*n_steps"):
        load_hyperparams("ppo", "Connector/Plane-v0", bad)
    bad.write_text("ppo:\n  default:\n    n_steps: 128\n")
    with pytest.raises(ConfigError, match=r"must set \['policy'\]"):
        load_hyperparams("ppo", "Connector/Plane-v0", bad)
    bad.write_text("- just\n- a list\n")
    with pytest.raises(ConfigError, match="mapping"):
        load_hyperparams("ppo", "Connector/Plane-v0", bad)
    with pytest.raises(ConfigError, match="valid: Connector/Chair-v0"):
        train("Connector/Table-v0", 0, steps=10, out=tmp_path / "x", progress=False)
    assert load_hyperparams("sac", "Connector/Chair-v0")["batch_size"] == 256
    with pytest.raises(ConfigError, match="below the leaderboard's 10000"):
        train("Connector/Plane-v0", 0, seed=10_000, steps=10, out=tmp_path / "x", progress=False)


@pytest.mark.parametrize(("task", "operation"), [("plane", 1), ("shoe_shelf", 1)])
def test_zero_residual_is_exactly_the_base_strategy(task, operation):
    """A residual policy that outputs zeros reproduces the grid search trial for trial (dowel, screw)."""
    seed = 10_003
    env = PolicyInputWrapper(
        AssemblyEnv(task, operation=operation), PolicyInputs(time_feature=True, residual="grid"), seed=seed
    )
    obs, _ = env.reset(seed=env_seed(task, operation, seed))  # the trial's env seed, as the runner resets
    assert obs.shape == (23 + 1 + 6,) and env.observation_space.contains(obs)
    steps, done = 0, False
    while not done:
        obs, _, terminated, truncated, _ = env.step(np.zeros(6))
        steps, done = steps + 1, terminated or truncated
    ours = env.unwrapped.outcome()
    grid = run_trial(TrialKey(task, operation, "grid", seed))
    assert (steps, ours.success, ours.translation_error) == (grid.steps, grid.success, grid.translation_error)
    assert grid.success  # a seed the grid solves, so the comparison covers a whole insertion


def _residual_run(
    inputs: PolicyInputs, seed: int, correction_once_seating: float
) -> tuple[int, bool, float, int]:
    """Plane operation 1 with a zero correction during the search and random corrections of the given size
    once the base strategy has the part going in; returns (steps, success, translation error, steps with the
    base seating)."""
    env = PolicyInputWrapper(AssemblyEnv("plane", operation=1), inputs, seed=seed)
    env.reset(seed=env_seed("plane", 1, seed))
    rng = np.random.default_rng(0)
    steps, seating, done = 0, 0, False
    while not done:
        if env.adapter.base_is_seating:
            action, seating = rng.uniform(-correction_once_seating, correction_once_seating, 3), seating + 1
        else:
            action = np.zeros(3)
        _, _, terminated, truncated, _ = env.step(action)
        steps, done = steps + 1, terminated or truncated
    outcome = env.unwrapped.outcome()
    return steps, outcome.success, outcome.translation_error, seating


def test_residual_until_inserted_leaves_the_seating_to_the_base_strategy():
    """Once the grid search has the dowel going in, a gated correction has no effect: the trial is the grid's
    own, even with full-size random corrections; without the gate the same corrections change the seating."""
    seed = 10_003
    grid = run_trial(TrialKey("plane", 1, "grid", seed))
    gated = PolicyInputs(
        residual="grid", controlled_axes=(0, 1, 2), residual_until_inserted=True, residual_scale=1.0
    )
    steps, success, error, seating = _residual_run(gated, seed, correction_once_seating=1.0)
    assert seating > 0 and grid.success
    assert (steps, success, error) == (grid.steps, grid.success, grid.translation_error)
    ungated = PolicyInputs(residual="grid", controlled_axes=(0, 1, 2), residual_scale=1.0)
    steps, success, error, seating = _residual_run(ungated, seed, correction_once_seating=1.0)
    assert seating > 0 and (steps, error) != (grid.steps, grid.translation_error)


def test_time_feature_is_the_fraction_of_the_budget_used():
    env = PolicyInputWrapper(AssemblyEnv("lego_figure", operation=0), PolicyInputs(time_feature=True))
    obs, info = env.reset(seed=1)
    assert obs.shape == (24,) and obs[-1] == 0.0
    budget, seen, done = info["step_budget"], [], False
    while not done:
        obs, _, terminated, truncated, _ = env.step(np.zeros(6))  # holds still above the part: never succeeds
        seen.append(float(obs[-1]))
        done = terminated or truncated
    assert truncated and len(seen) == budget == 400
    np.testing.assert_allclose(seen, np.arange(1, budget + 1) / budget, atol=1e-6)


def test_residual_policy_trains_and_evaluates_with_the_same_inputs(tmp_path):
    path = train(
        "Connector/Plane-v0",
        1,
        "ppo",
        steps=1024,
        seed=0,
        out=tmp_path / "res",
        eval_freq=10_000,
        n_eval=1,
        progress=False,
        residual="grid",
    )
    saved = yaml.safe_load((path.parent / "config.yml").read_text())
    assert saved["inputs"] == {
        "time_feature": True,
        "residual": "grid",
        "residual_scale": 0.5,
        "controlled_axes": [0, 1, 2],
        "residual_until_inserted": True,
        "turn_engaged_screw": False,
        "search_box": 0.0,
        "privileged_critic": False,
    }
    assert saved["hyperparams"]["curriculum"] is None  # the residual entry of hyperparams.yml applied
    # the run's own hyperparams.yml gives back exactly what it used, whatever the shipped defaults become
    again = load_hyperparams("ppo", "Connector/Plane-v0", path.parent / "hyperparams.yml", residual=True)
    assert again == {**saved["hyperparams"], **{k: v for k, v in saved["inputs"].items() if k != "residual"}}
    policy = TrainedPolicy(path, seed=10_000)
    assert policy.policy.observation_space.shape == (30,) and policy.policy.action_space.shape == (3,)
    with pytest.raises(RuntimeError, match="reset"):
        policy.act(np.zeros(23, np.float32))
    kw = {"tasks": ["plane"], "strategies": [f"policy:{path}", "grid"], "trials": 3, "operations": [1]}
    run_leaderboard(tmp_path / "lb", progress=False, **kw)
    records = load_records(tmp_path / "lb" / "trials.jsonl")
    by = {s: [r.success for r in records if r.strategy == s] for s in kw["strategies"]}
    assert len(by["grid"]) == 3 and len(by[f"policy:{path}"]) == 3
    # one PPO update barely moves the near-zero initial correction: the policy still solves what grid solves
    assert by[f"policy:{path}"] == by["grid"]


def test_env_kwargs_reach_the_training_envs_and_bad_ones_are_clear(tmp_path):
    vec = make_vec_env(
        "Connector/Plane-v0", 1, 2, 0, env_kwargs={"distance_weight": 0.0, "time_penalty": 0.5}
    )
    assert [e.unwrapped.config.time_penalty for e in vec.envs] == [0.5, 0.5]
    vec.reset()
    _, _, _, infos = vec.step(np.zeros((2, 6), np.float32))
    assert all(i["reward_terms"]["time"] == -0.5 and i["reward_terms"]["dist"] == 0.0 for i in infos)
    vec.close()
    for text, match in (
        ("env_kwargs: {time_penalti: 0.1}", r"unknown env_kwargs \['time_penalti'\]; valid: .*time_penalty"),
        ("env_kwargs: {operation: 3}", r"unknown env_kwargs \['operation'\]"),
        ("env_kwargs: [1, 2]", "env_kwargs must be a mapping"),
    ):
        bad = tmp_path / "bad.yml"
        bad.write_text(f"ppo:\n  default:\n    policy: MlpPolicy\n    {text}\n")
        with pytest.raises(ConfigError, match=match):
            load_hyperparams("ppo", "Connector/Plane-v0", bad)


def test_a_learning_rate_schedule_decays_linearly_and_bad_ones_are_clear(tmp_path):
    from connector_envs.rl.train import learning_rate_schedule

    good = tmp_path / "good.yml"
    good.write_text(
        "ppo:\n  default:\n    policy: MlpPolicy\n    n_steps: 64\n    batch_size: 64\n"
        "    learning_rate: {start: 1.0e-3, end: 1.0e-4}\n"
    )
    path = train(
        "Connector/Plane-v0",
        0,
        hyperparams=good,
        steps=128,
        out=tmp_path / "lr",
        eval_freq=10**6,
        progress=False,
    )
    from stable_baselines3 import PPO

    model = PPO.load(path)
    assert model.lr_schedule(1.0) == pytest.approx(1e-3) and model.lr_schedule(0.0) == pytest.approx(1e-4)
    assert model.lr_schedule(0.5) == pytest.approx(5.5e-4)
    rates = [
        float(r["train/learning_rate"])
        for r in csv.DictReader((path.parent / "progress.csv").open())
        if r.get("train/learning_rate")
    ]
    assert rates and rates[-1] < 1e-3  # the optimiser used the decaying rate
    saved = yaml.safe_load((path.parent / "hyperparams.yml").read_text())["ppo"]["Connector/Plane-v0"]
    assert saved["learning_rate"] == {"start": 1e-3, "end": 1e-4}  # reproducible as written
    for bad in ({"start": 1e-3}, {"start": 1e-3, "end": -1.0}, {"begin": 1e-3, "end": 1e-4}):
        with pytest.raises(ConfigError, match="learning_rate must be"):
            learning_rate_schedule(bad)
    text = "ppo:\n  default:\n    policy: MlpPolicy\n    learning_rate: {start: 1.0e-3, stop: 0}\n"
    (tmp_path / "bad.yml").write_text(text)
    with pytest.raises(ConfigError, match="learning_rate must be"):
        load_hyperparams("ppo", "Connector/Plane-v0", tmp_path / "bad.yml")


def test_residual_configuration_errors_are_clear(tmp_path):
    with pytest.raises(ValueError, match="valid: random, grid, hybrid, spiral"):
        PolicyInputs(residual="magic")
    with pytest.raises(ValueError, match="residual_scale"):
        PolicyInputs(residual="grid", residual_scale=0.0)
    with pytest.raises(ValueError, match="controlled_axes"):
        PolicyInputs(controlled_axes=(0, 6))
    bad = tmp_path / "bad.yml"
    bad.write_text("ppo:\n  default:\n    policy: MlpPolicy\n    residual_scale: -1\n")
    with pytest.raises(ConfigError, match="residual_scale"):
        train("Connector/Plane-v0", 0, hyperparams=bad, steps=10, out=tmp_path / "x", progress=False)


def test_selection_runs_every_saved_model_on_validation_seeds_only(trained, tmp_path):
    from connector_envs.rl.select import VALIDATION_SEED, select_checkpoint

    result = select_checkpoint(trained.parent, episodes=2, progress=False)
    steps = [r["steps"] for r in result["rows"]]
    assert steps == sorted(steps) and result["rows"][-1]["model"] == str(trained)  # checkpoints, then final
    assert len(steps) >= 2
    records = load_records(trained.parent / "selection" / "trials.jsonl")
    assert {r.seed for r in records} == {VALIDATION_SEED, VALIDATION_SEED + 1} and VALIDATION_SEED < 10_000
    for row in result["rows"]:
        mine = [r.success for r in records if r.strategy == f"policy:{row['model']}"]
        assert len(mine) == 2 and row["success"] == sum(mine) / 2
    grid = [r.success for r in records if r.strategy == "grid"]
    assert result["baseline"]["success"] == sum(grid) / 2
    best = max(r["success"] for r in result["rows"])
    chosen = next(r for r in result["rows"] if r["model"] == result["selected"])
    assert chosen["success"] == best and chosen["steps"] == min(
        r["steps"] for r in result["rows"] if r["success"] == best
    )
    for name in ("selection.csv", "selection.png", "selected.yml"):
        assert (trained.parent / "selection" / name).stat().st_size > 0
    assert (
        yaml.safe_load((trained.parent / "selection" / "selected.yml").read_text())["selected"]
        == result["selected"]
    )
    with pytest.raises(FileNotFoundError, match="not a training run"):
        select_checkpoint(tmp_path)
    with pytest.raises(ValueError, match="below the leaderboard's 10000"):
        select_checkpoint(trained.parent, episodes=1001)
    # from_step: only the later models are candidates (the trials already run are reused)
    last = max(steps)
    later = select_checkpoint(trained.parent, episodes=2, progress=False, from_step=last)
    assert [r["steps"] for r in later["rows"]] == [s for s in steps if s >= last] and later[
        "from_step"
    ] == last
    assert len(later["rows"]) < len(result["rows"])
    with pytest.raises(ValueError, match="saved at or after step"):
        select_checkpoint(trained.parent, episodes=2, progress=False, from_step=last + 1)


@pytest.mark.parametrize(
    ("body", "words"),
    [
        ("ppo:\n  default:\n    policy: MlpPolicy\n    seed: 3\n", "set by the trainer"),
        ("ppo:\n  default:\n    policy: MlpPolicy\n    verbose: 1\n", "set by the trainer"),
        ("ppo:\n  default:\n    policy: MlpPolicy\n    n_steps: -5\n", "n_steps must be a whole number >= 1"),
        ("ppo:\n  default:\n    policy: MlpPolicy\n    n_steps: 2.5\n", "n_steps must be a whole number"),
        (
            "ppo:\n  default:\n    policy: MlpPolicy\n    learning_rate: .nan\n",
            "learning_rate must be a finite",
        ),
        ("ppo:\n  default:\n    policy: MlpPolicy\n    gamma: 1.5\n", r"gamma must be a number in \(0, 1\]"),
        (
            "ppo:\n  default:\n    policy: MlpPolicy\n    learning_rate: {start: .inf, end: 1}\n",
            "learning_rate",
        ),
        ("ppo:\n  default:\n    policy: MlpPolicy\n  x: [1, 2\n", "not valid YAML at line 5"),
    ],
)
def test_bad_hyperparameter_files_are_clear_before_anything_runs(tmp_path, body, words):
    path = tmp_path / "h.yml"
    path.write_text(body)
    with pytest.raises(ConfigError, match=words) as err:
        load_hyperparams("ppo", "Connector/Plane-v0", path)
    assert "<unicode string>" not in str(err.value)


def test_every_shipped_hyperparameter_file_passes_the_checks():
    from pathlib import Path

    for algo in ("ppo", "sac"):  # the shipped defaults
        load_hyperparams(algo, "Connector/Plane-v0")
    runs = sorted(Path("baselines/rl").glob("*/hyperparams.yml"))  # each committed run's own
    assert runs
    algos = set()
    for f in runs:
        ((algo, section),) = yaml.safe_load(f.read_text()).items()
        (env_id,) = section
        load_hyperparams(algo, env_id, f)
        algos.add(algo)
    assert {"ppo", "recurrent_ppo"} <= algos


def test_non_utf8_hyperparameters_and_zero_steps_are_refused(tmp_path):
    path = tmp_path / "h.yml"
    path.write_bytes(b"ppo:\n  default:\n    policy: Mlp\xffPolicy\n")
    with pytest.raises(ConfigError, match="not UTF-8"):
        load_hyperparams("ppo", "Connector/Plane-v0", path)
    with pytest.raises(ConfigError, match="steps must be a whole number >= 1"):
        train("Connector/Plane-v0", 0, steps=0, out=tmp_path / "x", progress=False)
    with pytest.raises(ConfigError, match="torch_threads must be a whole number >= 1"):
        train("Connector/Plane-v0", 0, steps=10, out=tmp_path / "x", progress=False, torch_threads=0)
    assert not (tmp_path / "x").exists()  # nothing written


def test_tensorboard_logging_writes_the_training_scalars(tmp_path):
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    config = tmp_path / "tb.yml"
    config.write_text(
        "ppo:\n  default:\n    policy: MlpPolicy\n    n_steps: 64\n    batch_size: 64\n"
        f"    tensorboard_log: {tmp_path / 'tb'}\n"
    )
    train(
        "Connector/Plane-v0",
        0,
        hyperparams=config,
        steps=128,
        out=tmp_path / "run",
        eval_freq=10**6,
        progress=False,
    )
    events = list((tmp_path / "tb" / "run").glob("events.out.tfevents.*"))
    assert len(events) == 1
    scalars = EventAccumulator(str(events[0])).Reload().Tags()["scalars"]
    assert "train/value_loss" in scalars and "time/fps" in scalars
    assert (tmp_path / "run" / "progress.csv").stat().st_size > 0  # the CSV log as before
    # positive control: without tensorboard_log no event file is written
    train("Connector/Plane-v0", 0, steps=64, out=tmp_path / "plain", eval_freq=10**6, progress=False)
    assert not list(tmp_path.rglob("plain/events.out.tfevents.*"))


def test_a_variant_bound_is_validated_and_evaluated_at_that_bound(trained, tmp_path, monkeypatch, capsys):
    """select validates at the bound the run trained at (its curriculum's end, else its env_kwargs) unless
    told; evaluate runs the protocol's 3 mm unless told, and a variant goes into its own folder, its paired
    comparison counting only that bound's trials."""
    import json

    from connector_envs.cli import main
    from connector_envs.rl.select import select_checkpoint
    from connector_envs.strategies.policy_files import trained_perturbation

    assert trained_perturbation({"hyperparams": {"curriculum": {"end": 0.005}}}) == 0.005
    assert trained_perturbation({"hyperparams": {"env_kwargs": {"perturbation": 0.004}}}) == 0.004
    assert trained_perturbation({"hyperparams": {}}) == 0.003
    result = select_checkpoint(trained.parent, episodes=1, progress=False, perturbation=0.005)
    records = load_records(trained.parent / "selection" / "trials.jsonl")
    assert result["perturbation"] == 0.005 and {r.perturbation for r in records} >= {0.005}
    assert select_checkpoint(trained.parent, episodes=1, progress=False)["perturbation"] == 0.003
    monkeypatch.chdir(tmp_path)
    args = ["evaluate", "--policy", str(trained), "--env", "plane", "--operation", "0", "--trials", "1"]
    assert main([*args, "--compare", "grid", "--in-process"]) == 0
    assert main([*args, "--compare", "grid", "--in-process", "--perturbation", "0.005"]) == 0
    base = tmp_path / "out" / "evaluate" / trained.parent.name
    assert {r.perturbation for r in load_records(base / "plane-op0" / "trials.jsonl")} == {0.003}
    variant = base / "plane-op0-5mm"
    assert {r.perturbation for r in load_records(variant / "trials.jsonl")} == {0.005}
    assert json.loads((variant / "paired.json").read_text())[0]["pairs"] == 1
    captured = capsys.readouterr()
    assert "plane-op0-5mm/" in captured.out
    # the evaluation's protocol is held against the one the run recorded, and each difference named
    assert yaml.safe_load((trained.parent / "config.yml").read_text())["protocol"] == PAPER.record()
    assert captured.err.count("they differ in") == 1  # the 5 mm evaluation, not the paper's one
    assert "perturbation: 0.003 != 0.005 (trained: evaluated)" in captured.err
    assert main([*args, "--compare", "grid", "--in-process", "--set", "insertion_budget=5"]) == 0
    assert "insertion_budget: 400 != 5" in capsys.readouterr().err
    assert {r.steps <= 5 for r in load_records(next(base.glob("plane-op0-*[0-9a-f]")) / "trials.jsonl")} == {
        True
    }


def test_a_run_goes_on_from_a_saved_model_into_a_new_folder(trained, tmp_path, monkeypatch):
    """--resume-from: the new run starts from the saved model's weights, step count and observation
    statistics (checked at the moment training starts), counts on to --steps in all, and says where it
    came from; the earlier run is left as it was. A model of another kind of run is refused, and so is a
    total that is not more than what was trained."""
    import io
    import json
    import zipfile

    import torch
    from stable_baselines3 import PPO

    from connector_envs.strategies.policy_files import ObservationStats

    source_stats = ObservationStats.load(trained.parent / "vecnormalize.npz")
    before = (trained.parent / "progress.csv").read_text()
    seen = {}
    learn = PPO.learn

    def spy(self, *args, **kwargs):  # the model as training starts
        seen["steps"] = self.num_timesteps
        seen["weights"] = {k: v.clone() for k, v in self.policy.state_dict().items()}
        seen["mean"] = self.get_vec_normalize_env().obs_rms.mean.copy()
        return learn(self, *args, **kwargs)

    monkeypatch.setattr(PPO, "learn", spy)
    out = tmp_path / "more"
    kw = {"eval_freq": 1024, "n_eval": 1, "progress": False, "resume_from": trained}
    path = train("Connector/Plane-v0", 0, "ppo", steps=4096, out=out, **kw)
    with zipfile.ZipFile(trained) as z:
        done = json.loads(z.read("data"))["num_timesteps"]
        weights = torch.load(io.BytesIO(z.read("policy.pth")), weights_only=True)
    assert seen["steps"] == done >= 2048
    for k, v in weights.items():
        torch.testing.assert_close(seen["weights"][k], v)
    np.testing.assert_allclose(seen["mean"], source_stats.mean)
    config = yaml.safe_load((out / "config.yml").read_text())
    assert config["resumed_from"] == {"model": str(trained), "steps": done} and config["steps"] == 4096
    steps = [int(float(r["time/total_timesteps"])) for r in csv.DictReader((out / "progress.csv").open())]
    assert steps[0] > done and steps[-1] >= 4096
    assert (trained.parent / "progress.csv").read_text() == before and path == out / "model.zip"
    with pytest.raises(ConfigError, match=r"another kind of run.*operation"):
        train("Connector/Plane-v0", 1, "ppo", steps=4096, out=tmp_path / "x", **kw)
    with pytest.raises(ConfigError, match=r"trained .* steps already"):
        train("Connector/Plane-v0", 0, "ppo", steps=2048, out=tmp_path / "y", **kw)


def test_a_run_trains_under_the_protocol_it_is_given_and_records_it(tmp_path):
    from connector_envs.strategies.policy_files import trained_protocol

    quiet = PAPER.with_settings(sensor_noise=0.5)
    path = train(
        "Connector/Plane-v0",
        0,
        "ppo",
        steps=256,
        out=tmp_path,
        eval_freq=10**6,
        n_eval=1,
        progress=False,
        protocol=quiet,
    )
    config = yaml.safe_load((path.parent / "config.yml").read_text())
    assert config["hyperparams"]["env_kwargs"]["sensor_noise"] == 0.5  # the envs it trained in had it
    assert trained_protocol(config).sha == config["protocol"]["sha"]
    assert config["protocol"]["sensor_noise"] == 0.5 and config["protocol"]["sha"] != PAPER.sha
    # a run made before runs recorded it: its env_kwargs and its curriculum's end are its protocol
    legacy = {"hyperparams": {"env_kwargs": {"sensor_noise": 0.5}, "curriculum": {"end": 0.005}}}
    assert trained_protocol(legacy) == PAPER.with_settings(sensor_noise=0.5, perturbation=0.005)


def test_training_says_and_records_the_steps_it_really_trains(tmp_path, capsys):
    """PPO learns in whole rollouts (n_envs x n_steps): 100 steps asked are 1024 trained, and the run says so
    in its note, config.yml and model (it once said 100 while training 1024)."""
    import yaml
    from stable_baselines3 import PPO

    out = tmp_path / "run"
    train("Connector/Plane-v0", 0, "ppo", steps=100, out=out, eval_freq=10**6, n_eval=1, progress=False)
    config = yaml.safe_load((out / "config.yml").read_text())
    rollout = config["hyperparams"]["n_envs"] * config["hyperparams"]["n_steps"]
    assert rollout > 100  # positive control: a rollout is longer than the steps asked
    assert config["steps"] == rollout == PPO.load(out / "model.zip").num_timesteps
    assert f"training to {rollout} steps (100 asked)" in capsys.readouterr().err
