"""RL variants: the asymmetric critic (ground truth for the critic only, never for the actor that is
evaluated), the recurrent policy (its memory is carried across steps and cleared at reset), residuals on
the Hybrid, and the shipped policies reachable by name."""

from __future__ import annotations

import pytest

pytest.importorskip("stable_baselines3")

from pathlib import Path

import numpy as np
import torch
import yaml

from connector_envs.benchmark import TrialKey, env_seed, load_records, run_leaderboard, run_trial
from connector_envs.cli import main
from connector_envs.contract import OBS_SIZE, PUBLIC_INFO
from connector_envs.env import AssemblyEnv
from connector_envs.registry import ENV_IDS
from connector_envs.rl.inputs import PolicyInputWrapper
from connector_envs.rl.privileged import PRIVILEGED_KEYS, PRIVILEGED_SIZE
from connector_envs.rl.train import ConfigError, train
from connector_envs.strategies.learned import PolicyInputs, TrainedPolicy
from connector_envs.strategies.policy_files import Actor
from connector_envs.strategies.shipped import resolve_policy, shipped_policies

SMALL = """
ppo:
  default:
    policy: MlpPolicy
    n_steps: 256
    batch_size: 128
    time_feature: true
    privileged_critic: true
    policy_kwargs: {net_arch: [32, 32]}
recurrent_ppo:
  default:
    policy: MlpLstmPolicy
    n_steps: 128
    batch_size: 128
    n_epochs: 1
    time_feature: true
    policy_kwargs: {net_arch: [32], lstm_hidden_size: 16}
"""


@pytest.fixture(scope="module")
def hyperparams(tmp_path_factory):
    path = tmp_path_factory.mktemp("hp") / "small.yml"
    path.write_text(SMALL)
    return path


@pytest.fixture(scope="module")
def asymmetric(tmp_path_factory, hyperparams):
    out = tmp_path_factory.mktemp("asym")
    return train(
        "Connector/Plane-v0",
        1,
        "ppo",
        steps=512,
        seed=0,
        out=out,
        eval_freq=10_000,
        n_eval=1,
        progress=False,
        hyperparams=hyperparams,
    )


def test_the_critic_sees_ground_truth_and_the_actor_does_not(asymmetric):
    """During training the observation ends in the privileged features; the actor's action does not move
    when they change, the critic's value does (the positive control: they do reach the critic)."""
    from stable_baselines3 import PPO

    model = PPO.load(asymmetric, device="cpu")  # our own file, written by this test
    n = OBS_SIZE + 1  # the observation and the time feature
    assert model.observation_space.shape == (n + PRIVILEGED_SIZE,)
    assert model.policy.pi_features_extractor(torch.zeros(1, n + PRIVILEGED_SIZE)).shape == (1, n)
    x = torch.zeros(4, n + PRIVILEGED_SIZE)
    x[:, n:] = torch.linspace(-3, 3, 4)[:, None] * torch.ones(PRIVILEGED_SIZE)
    with torch.no_grad():
        actions = model.policy.get_distribution(x).get_actions(deterministic=True)
        values = model.policy.predict_values(x)
    assert torch.equal(actions, actions[:1].expand_as(actions))
    assert values.unique().numel() == 4
    config = yaml.safe_load((asymmetric.parent / "config.yml").read_text())
    assert config["inputs"]["privileged_critic"] is True and config["hyperparams"]["policy"] == "MlpPolicy"


def test_privileged_features_are_the_ground_truth_of_the_step():
    """The wrapper appends the hidden offset and the true errors (in units of the perturbation bound)."""
    env = PolicyInputWrapper(AssemblyEnv("plane", operation=1), PolicyInputs(privileged_critic=True))
    obs, info = env.reset(seed=3)
    assert obs.shape == (OBS_SIZE + PRIVILEGED_SIZE,) and env.observation_space.contains(obs)
    np.testing.assert_allclose(obs[OBS_SIZE : OBS_SIZE + 3], info["hidden_offset"] / 0.003, atol=1e-5)
    assert np.abs(info["hidden_offset"]).max() > 1e-4  # a real offset, so the check above is not vacuous
    assert set(PRIVILEGED_KEYS).isdisjoint(PUBLIC_INFO)


def test_an_evaluated_asymmetric_policy_is_its_actor_on_the_observation_only(asymmetric):
    """Evaluation rebuilds the actor alone, whose input is the policy input; it refuses anything longer,
    and what the env hides (info's ground truth) cannot change its action."""
    from stable_baselines3 import PPO

    policy = TrainedPolicy(asymmetric)
    n = OBS_SIZE + 1
    assert isinstance(policy.policy, Actor) and policy.policy.observation_shape == (n,)
    assert policy.stats is not None and policy.stats.mean.shape == (n,)
    with pytest.raises(ValueError, match="policy input"):
        policy.policy.predict(np.zeros(n + PRIVILEGED_SIZE, np.float32))
    env = AssemblyEnv("plane", operation=1)
    obs, info = env.reset(seed=10_000)
    lying = {**info, "hidden_offset": np.ones(3), "held_attachment_error": -np.ones(3)}
    first = TrainedPolicy(asymmetric)
    first.reset(obs, info)
    second = TrainedPolicy(asymmetric)
    second.reset(obs, lying)
    np.testing.assert_array_equal(first.act(obs), second.act(obs))
    # the actor alone acts exactly like the whole trained network on the same (normalised) input
    model = PPO.load(asymmetric, device="cpu")
    x = policy.stats.normalize(np.concatenate([obs, [0.0]]).astype(np.float32))
    full = np.concatenate([x, np.zeros(PRIVILEGED_SIZE, np.float32)])
    np.testing.assert_allclose(
        policy.policy.predict(x)[0], model.predict(full, deterministic=True)[0], atol=1e-6
    )


def test_the_privileged_critic_is_for_ppo_only(tmp_path):
    hp = tmp_path / "hp.yml"
    hp.write_text("sac:\n  default:\n    policy: MlpPolicy\n    privileged_critic: true\n")
    with pytest.raises(ConfigError, match="privileged_critic needs algo ppo"):
        train("Connector/Plane-v0", 1, "sac", steps=10, out=tmp_path / "x", progress=False, hyperparams=hp)


def test_a_recurrent_policy_carries_its_memory_and_forgets_it_at_reset(tmp_path, hyperparams):
    path = train(
        "Connector/Plane-v0",
        1,
        "recurrent_ppo",
        steps=256,
        seed=0,
        out=tmp_path / "rec",
        eval_freq=10_000,
        n_eval=1,
        progress=False,
        hyperparams=hyperparams,
    )
    policy = TrainedPolicy(path)
    env = AssemblyEnv("plane", operation=1)
    obs, info = env.reset(seed=10_000)
    policy.reset(obs, info)
    first, again = policy.act(obs), policy.act(obs)
    assert not np.array_equal(first, again)  # the same observation, another memory
    policy.reset(obs, info)
    np.testing.assert_array_equal(policy.act(obs), first)  # reset forgets
    run_leaderboard(
        tmp_path / "lb",
        tasks=["plane"],
        strategies=[f"policy:{path}"],
        trials=2,
        operations=[1],
        progress=False,
    )
    assert len(load_records(tmp_path / "lb" / "trials.jsonl")) == 2


@pytest.mark.parametrize("base", ["hybrid", "spiral"])
def test_a_zero_residual_on_a_stronger_base_is_exactly_that_base(base):
    """The stronger bases work as residual bases too: with a zero correction the trial is the base's."""
    seed = 10_001
    env = PolicyInputWrapper(
        AssemblyEnv("plane", operation=11), PolicyInputs(time_feature=True, residual=base), seed=seed
    )
    env.reset(seed=env_seed("plane", 11, seed))
    steps, done = 0, False
    while not done:
        _, _, terminated, truncated, _ = env.step(np.zeros(6))
        steps, done = steps + 1, terminated or truncated
    ours, hybrid = env.unwrapped.outcome(), run_trial(TrialKey("plane", 11, base, seed))
    assert (steps, ours.success, ours.translation_error) == (
        hybrid.steps,
        hybrid.success,
        hybrid.translation_error,
    )
    assert hybrid.success and hybrid.steps > 20  # a whole search and insertion


def test_shipped_policies_by_name_act_like_their_source_models(capsys):
    shipped = shipped_policies()
    assert {"plane-op9", "plane-op1", "shoe-shelf-op1", "lego-op7", "lego-op7-ppo"} <= set(shipped)
    compared = 0
    for name, model in shipped.items():
        card = yaml.safe_load((model.parent / "card.yml").read_text())
        source_path = Path(__file__).resolve().parents[1] / card["source"]
        if not source_path.is_file():  # a pick whose checkpoint was not committed: the package is its copy
            continue
        compared += 1
        source = TrainedPolicy(source_path)
        by_name = TrainedPolicy(name)
        assert by_name.inputs == source.inputs
        config = yaml.safe_load((model.parent / "config.yml").read_text())
        task = ENV_IDS[config["env"]]
        env = AssemblyEnv(task, operation=config["operation"])
        obs, info = env.reset(seed=10_000)
        source.reset(obs, info)
        by_name.reset(obs, info)
        for _ in range(5):
            a = by_name.act(obs)
            np.testing.assert_array_equal(a, source.act(obs))
            obs, *_ = env.step(a)
    assert compared >= 4  # the three older picks and lego-op7-ppo are committed beside their runs
    with pytest.raises(FileNotFoundError, match="shipped: lego-op7, lego-op7-ppo, plane-op1, plane-op9"):
        resolve_policy("plane-op99")
    assert main(["policies"]) == 0
    assert "plane-op9: Connector/Plane-v0 operation 9" in capsys.readouterr().out


def test_a_shipped_policy_runs_on_the_leaderboard_by_name(tmp_path):
    run_leaderboard(
        tmp_path, tasks=["plane"], strategies=["policy:plane-op9"], trials=1, operations=[9], progress=False
    )
    (record,) = load_records(tmp_path / "trials.jsonl")
    assert record.strategy == "policy:plane-op9" and len(record.model_sha) == 16


def test_a_policy_file_is_read_once_until_it_changes(tmp_path):
    """A leaderboard makes a policy per trial: the network is shared while the file is the same, and a new
    file at the same path is read again (its actions, not the old one's)."""
    import os
    import shutil

    folder = tmp_path / "run"
    shutil.copytree(resolve_policy("plane-op9").parent, folder)
    model = folder / "model.zip"
    first = TrainedPolicy(model)
    assert TrainedPolicy(model).policy is first.policy
    env = AssemblyEnv("plane", operation=9)
    obs, info = env.reset(seed=10_000)
    first.reset(obs, info)
    before = first.act(obs)
    shutil.copyfile(resolve_policy("plane-op1"), model)  # other weights, same inputs
    os.utime(model, ns=(1, 1))  # a new version even on a coarse clock
    second = TrainedPolicy(model)
    assert second.policy is not first.policy
    second.reset(obs, info)
    assert not np.array_equal(second.act(obs), before)


def _lateral_motion_before_contact(make, hide: bool, seeds: range) -> tuple[np.ndarray, np.ndarray]:
    """For each seed: the held part's lateral motion from the start until the wrist first feels a contact
    (|force| > 2 N; the sensor noise is 0.1 N), and the hidden offset (LEGO op 7)."""
    from connector_envs.contract import OBS
    from connector_envs.strategies import Episode, HideGroundTruth

    env = AssemblyEnv("lego_figure", operation=7)
    motion, offsets = [], []
    for seed in seeds:
        episode = Episode(HideGroundTruth(env) if hide else env, make(seed), seed=seed)
        start = episode.obs[OBS.believed_error][:2].copy()
        offsets.append(env.ground_truth().hidden_offset[:2].copy())
        for step in episode:
            if np.linalg.norm(step.obs[OBS.force]) > 2.0:
                break
        motion.append(episode.obs[OBS.believed_error][:2] - start)
    return np.array(motion), np.array(offsets)


def test_the_from_scratch_policy_finds_the_offset_by_touching_not_before():
    """lego-op7-ppo solves LEGO op 7 in ~19 steps: its motion before the first contact must not point at
    the hidden offset (it would be reading it from the observation). Positive control: the oracle, which
    reads the ground truth, moves to the offset before it touches."""
    from connector_envs.strategies import Oracle

    seeds = range(9_500, 9_530)  # validation seeds
    motion, offsets = _lateral_motion_before_contact(
        lambda s: TrainedPolicy("lego-op7-ppo", seed=s), True, seeds
    )
    assert np.linalg.norm(offsets, axis=1).mean() > 1.5e-3  # offsets of the protocol's size (3 mm bound)
    for axis in range(2):
        assert abs(np.corrcoef(motion[:, axis], offsets[:, axis])[0, 1]) < 0.4
    oracle_motion, oracle_offsets = _lateral_motion_before_contact(lambda s: Oracle(), False, seeds)
    for axis in range(2):
        assert np.corrcoef(oracle_motion[:, axis], oracle_offsets[:, axis])[0, 1] > 0.9
