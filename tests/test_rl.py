"""RL baselines: a short training run that saves, reloads and evaluates; deterministic evaluation;
clear configuration errors."""

from __future__ import annotations

import pytest

pytest.importorskip("stable_baselines3")

from connector_envs.leaderboard import load_records, run_leaderboard
from connector_envs.rl.policy import TrainedPolicy
from connector_envs.rl.train import ConfigError, load_hyperparams, train


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    out = tmp_path_factory.mktemp("ppo")
    path = train(
        "Connector/Plane-v0", 0, "ppo", steps=2048, seed=0, out=out, eval_freq=1024, n_eval=1, progress=False
    )
    return path


def test_short_training_saves_everything(trained):
    out = trained.parent
    for name in ("model.zip", "vecnormalize.pkl", "progress.csv", "learning_curve.png", "config.yml"):
        assert (out / name).stat().st_size > 0, name
    assert list((out / "checkpoints").glob("model_*.zip"))
    header = (out / "progress.csv").read_text().splitlines()[0]
    assert "time/total_timesteps" in header and "train/perturbation" in header  # the curriculum ran


def test_saved_policy_reloads_and_evaluates_deterministically(trained, tmp_path):
    policy = TrainedPolicy(trained)
    assert policy.rms is not None  # observation statistics came along
    kw = {
        "tasks": ["plane"],
        "strategies": [f"policy:{trained}"],
        "trials": 2,
        "operations": [0],
        "progress": False,
    }
    run_leaderboard(tmp_path / "a", **kw)
    run_leaderboard(tmp_path / "b", **kw)

    def essence(p):
        return [(r.seed, r.success, r.steps, r.translation_error) for r in load_records(p / "trials.jsonl")]

    assert essence(tmp_path / "a") == essence(tmp_path / "b")
    assert len(essence(tmp_path / "a")) == 2


def test_configuration_errors_are_clear(tmp_path):
    with pytest.raises(ConfigError, match="valid: ppo, sac"):
        load_hyperparams("dqn", "Connector/Plane-v0")
    bad = tmp_path / "bad.yml"
    bad.write_text("ppo:\n  default:\n    n_step: 128\n")
    with pytest.raises(ConfigError, match=r"unknown ppo hyperparameters \['n_step'\]; valid: .*n_steps"):
        load_hyperparams("ppo", "Connector/Plane-v0", bad)
    bad.write_text("- just\n- a list\n")
    with pytest.raises(ConfigError, match="mapping"):
        load_hyperparams("ppo", "Connector/Plane-v0", bad)
    with pytest.raises(ConfigError, match="valid: Connector/Chair-v0"):
        train("Connector/Table-v0", 0, steps=10, out=tmp_path / "x", progress=False)
    assert load_hyperparams("sac", "Connector/Chair-v0")["batch_size"] == 256
