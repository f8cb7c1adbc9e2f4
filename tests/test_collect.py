"""Demonstrations: a strategy's episodes recorded into a Minari dataset, loaded back with minari and
replayed to the same outcome; the hidden offset is kept apart from what a learner reads."""

from __future__ import annotations

import json

import numpy as np
import pytest

from connector_envs.protocol import PAPER

minari = pytest.importorskip("minari")

from connector_envs.cli import main  # noqa: E402
from connector_envs.collect import GROUND_TRUTH, collect  # noqa: E402
from connector_envs.env import AssemblyEnv  # noqa: E402


def test_a_collected_dataset_loads_and_replays_to_the_same_outcome(tmp_path, monkeypatch):
    folder = collect("plane", 1, "grid", 3, tmp_path, progress=False)
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(tmp_path))
    dataset = minari.load_dataset("connector-envs/plane-op1-grid-v0")
    truth = [json.loads(line) for line in (folder / GROUND_TRUTH).read_text().splitlines()]
    assert dataset.total_episodes == 3 and len(truth) == 3
    meta = list(dataset.storage.get_episode_metadata(range(3)))
    env = AssemblyEnv("plane", operation=1)
    for episode, m, t in zip(dataset.iterate_episodes(), meta, truth, strict=True):
        assert len(episode.actions) == t["steps"] and len(episode.observations) == t["steps"] + 1
        obs, _ = env.reset(seed=int(m["seed"]))  # the episode's own reset seed, from Minari's metadata
        np.testing.assert_array_equal(obs, episode.observations[0])
        np.testing.assert_allclose(env.ground_truth().hidden_offset, t["hidden_offset"])
        for action, recorded, reward in zip(
            episode.actions, episode.observations[1:], episode.rewards, strict=True
        ):
            obs, r, terminated, _, _ = env.step(action)
            np.testing.assert_array_equal(obs, recorded)
            assert r == pytest.approx(reward)
        assert terminated == bool(episode.terminations[-1]) and env.outcome().success == t["success"]
        # the outcome inside the dataset: the episode's metadata and its last step's info
        assert m["success"] == t["success"] and m["steps"] == t["steps"] and m["sim_fault"] == ""
        assert bool(episode.infos["is_success"][-1]) == t["success"]
        assert not np.any(episode.infos["is_success"][:-1]) and not np.any(episode.infos["sim_unstable"])
    assert sum(t["success"] for t in truth) >= 2  # positive control: Grid solves plane op 1 nearly always
    assert all(np.any(np.asarray(t["hidden_offset"]) != 0) for t in truth)
    # what a learner reads holds no ground truth: only the public numbers of the info
    assert set(episode.infos) == {
        "is_success",
        "sim_unstable",
        "operation",
        "step_budget",
        "screw_pitch",
        "attachment_diameter",
        "insertion_depth",
        "perturbation",
    }
    # the protocol's every setting, so that the spec recreates the env of the episodes whatever defaults become
    assert dataset.spec.env_spec.kwargs == {"task": "plane", "operation": 1, **PAPER.settings()}
    assert dataset.storage.metadata["success_rate"] == pytest.approx(sum(t["success"] for t in truth) / 3)


def test_a_failed_episode_says_so_inside_the_dataset(tmp_path, monkeypatch):
    """Random Search nearly never solves a screw in its budget: its episode's metadata and infos say
    failure (the positive control of the success above)."""
    collect("shoe_shelf", 1, "random", 1, tmp_path, progress=False)
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(tmp_path))
    dataset = minari.load_dataset("connector-envs/shoe-shelf-op1-random-v0")
    (m,) = dataset.storage.get_episode_metadata([0])
    episode = next(dataset.iterate_episodes())
    assert not m["success"] and not np.any(episode.infos["is_success"])
    assert m["steps"] == len(episode.actions) and dataset.storage.metadata["success_rate"] == 0.0


def test_collect_refuses_the_leaderboard_seeds_and_an_existing_dataset(tmp_path, capsys):
    base = ["collect", "lego_figure", "--operation", "4", "--episodes", "1", "--out", str(tmp_path)]
    assert main([*base, "--seed", "9999", "--episodes", "2"]) == 2
    assert "reach the leaderboard's" in capsys.readouterr().err
    assert main([*base, "--strategy", "random"]) == 0
    assert "connector-envs/lego-figure-op4-random-v0" in capsys.readouterr().out
    assert main([*base, "--strategy", "random"]) == 2  # nothing overwritten
    assert "already holds" in capsys.readouterr().err


def test_collect_leaves_the_callers_minari_path_as_it_was(tmp_path, monkeypatch):
    import os

    monkeypatch.setenv("MINARI_DATASETS_PATH", str(tmp_path / "mine"))
    folder = collect("plane", 1, "grid", 1, tmp_path / "out", progress=False)
    assert folder.is_relative_to((tmp_path / "out").resolve())  # written where asked ...
    assert os.environ["MINARI_DATASETS_PATH"] == str(tmp_path / "mine")  # ... and the setting restored
    monkeypatch.delenv("MINARI_DATASETS_PATH")
    collect("plane", 1, "grid", 1, tmp_path / "other", progress=False)
    assert "MINARI_DATASETS_PATH" not in os.environ
