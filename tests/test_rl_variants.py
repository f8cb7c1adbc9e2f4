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
from connector_envs.strategies.shipped import policy_card, resolve_policy, shipped_policies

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
    with pytest.raises(FileNotFoundError, match="shipped: chair-op5-ppo, lego-op7, lego-op7-ppo, plane-op1"):
        resolve_policy("plane-op99")
    assert main(["policies"]) == 0
    assert "plane-op9: Connector/Plane-v0 operation 9" in capsys.readouterr().out
    # a policy trained at a variant's bound says so (its video and evaluations use it)
    assert policy_card("shoe-shelf-op4-ppo-5mm")["perturbation"] == 0.005
    assert policy_card("lego-op7-ppo")["perturbation"] == 0.003


def test_a_shipped_policy_runs_on_the_leaderboard_by_name(tmp_path):
    run_leaderboard(
        tmp_path, tasks=["plane"], strategies=["policy:plane-op9"], trials=1, operations=[9], progress=False
    )
    (record,) = load_records(tmp_path / "trials.jsonl")
    # the model's sha and, the policy being a residual one over the Grid, the Grid's version
    from connector_envs.strategies.search import STRATEGIES

    grid = f"+grid-{STRATEGIES['grid'].version}"
    assert record.strategy == "policy:plane-op9" and record.model_sha == record.model_sha[:16] + grid


def test_a_residual_policys_records_go_stale_when_its_base_strategy_changes(tmp_path, monkeypatch):
    from connector_envs.benchmark.records import is_current, model_fingerprint
    from connector_envs.strategies.search import STRATEGIES

    kw = {"tasks": ["plane"], "strategies": ["policy:plane-op9"], "trials": 1, "operations": [9]}
    run_leaderboard(tmp_path, progress=False, **kw)
    (record,) = load_records(tmp_path / "trials.jsonl")
    assert is_current(record)
    plain = model_fingerprint("policy:chair-op5-ppo")  # a policy of its own, no base strategy
    monkeypatch.setattr(STRATEGIES["grid"], "version", STRATEGIES["grid"].version + 1)  # the Grid changed
    assert not is_current(record)
    assert model_fingerprint("policy:chair-op5-ppo") == plain  # positive control: only residual ones change
    board = run_leaderboard(tmp_path, progress=False, **kw)
    assert board["trials"] == 1 and len(load_records(tmp_path / "trials.jsonl")) == 2  # rerun, the old kept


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


def _lateral_motion_before_contact(
    make, hide: bool, seeds: range, task: str = "lego_figure", operation: int = 7, bound: float = 0.003
) -> tuple[np.ndarray, np.ndarray]:
    """For each seed: the held part's lateral motion from the start until the wrist first feels a contact
    (|force| > 2 N; the sensor noise is 0.1 N), and the hidden offset."""
    from connector_envs.contract import OBS
    from connector_envs.strategies import Episode, HideGroundTruth

    env = AssemblyEnv(task, operation=operation, perturbation=bound)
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


@pytest.mark.parametrize(
    ("policy", "task", "operation", "bound"),
    [
        ("lego-op7-ppo", "lego_figure", 7, 0.003),
        ("shoe-shelf-op4-ppo-5mm", "shoe_shelf", 4, 0.005),
    ],
)
def test_the_from_scratch_policy_finds_the_offset_by_touching_not_before(policy, task, operation, bound):
    """A policy without a scripted base that solves its operation in a few dozen steps (lego-op7-ppo: ~19)
    must not move towards the hidden offset before its first contact (it would be reading it from the
    observation). Positive control: the oracle, which reads the ground truth, moves to the offset before
    it touches."""
    from connector_envs.strategies import Oracle

    seeds = range(9_500, 9_530)  # validation seeds
    where = {"task": task, "operation": operation, "bound": bound}
    motion, offsets = _lateral_motion_before_contact(
        lambda s: TrainedPolicy(policy, seed=s), True, seeds, **where
    )
    assert np.linalg.norm(offsets, axis=1).mean() > bound / 2  # offsets of the bound's size
    for axis in range(2):
        assert abs(np.corrcoef(motion[:, axis], offsets[:, axis])[0, 1]) < 0.4
    oracle_motion, oracle_offsets = _lateral_motion_before_contact(lambda s: Oracle(), False, seeds, **where)
    for axis in range(2):
        assert np.corrcoef(oracle_motion[:, axis], oracle_offsets[:, axis])[0, 1] > 0.9


def _handover_trial(inputs: PolicyInputs, seed: int, after_engaged: np.ndarray | None = None):
    """Shoe shelf operation 1 (a screw) stepped one env step at a time through ``inputs``, as an evaluated
    policy is: the policy's translation that of the oracle (the test gives it the ground truth: it checks
    the hand-over, not a search) until the screw engages, then ``after_engaged`` (default: the same).
    Returns (success, screw progress, the env's rewards, the step the screw engaged at, the actions the
    env received once engaged)."""
    from connector_envs.contract import screw_engaged
    from connector_envs.strategies.learned import InputAdapter
    from connector_envs.strategies.reference import Oracle

    env = AssemblyEnv("shoe_shelf", operation=1)
    obs, info = env.reset(seed=seed)
    adapter, oracle = InputAdapter(inputs), Oracle()
    adapter.reset(obs, info)
    oracle.reset(obs, info)
    done, rewards, engaged_at, engaged_actions = False, [], None, []
    while not done:
        engaged = screw_engaged(obs)
        engaged_at = len(rewards) if engaged and engaged_at is None else engaged_at
        policy = oracle.act(obs, info)[:3] if not engaged or after_engaged is None else after_engaged
        action = adapter.action(policy)
        obs, reward, terminated, truncated, info = env.step(action)
        adapter.observe(obs)
        rewards.append(reward)
        if engaged:
            engaged_actions.append(action)
        done = terminated or truncated
    return bool(info["is_success"]), float(info["screw_progress"]), rewards, engaged_at, engaged_actions


HANDOVER = PolicyInputs(controlled_axes=(0, 1, 2), turn_engaged_screw=True)


def test_an_engaged_screw_is_turned_home_by_the_scripted_turn_whatever_the_policy_says():
    """turn_engaged_screw: a translation-only policy that puts the screw on its hole gets it driven home
    (the action once engaged is the scripted turn, whatever the policy outputs); without the hand-over the
    same policy engages the screw and never turns it (the positive control that the turn is needed)."""
    from connector_envs.strategies.base import screw_turn

    success, progress, _, engaged_at, actions = _handover_trial(HANDOVER, 9_500, np.ones(3, np.float32))
    assert success and progress > 0.99 and engaged_at is not None
    np.testing.assert_array_equal(np.array(actions), np.tile(screw_turn(0.0018), (len(actions), 1)))
    success, progress, _, engaged_at, actions = _handover_trial(
        PolicyInputs(controlled_axes=(0, 1, 2)), 9_500
    )
    assert not success and engaged_at is not None and progress < 0.2


def test_in_training_the_scripted_turn_is_one_decision_with_the_turns_reward():
    """The training wrapper runs the hand-over to the episode's end inside the step where the screw
    engages: the policy makes only the decisions it has, and that step's reward is the env's rewards of
    the same trial stepped one by one, discounted from that step on (the decision's discounted return is
    unchanged)."""
    from connector_envs.strategies.reference import Oracle

    seed = 9_500
    success, _, rewards, engaged_at, _ = _handover_trial(HANDOVER, seed)
    gamma = 0.99
    env = PolicyInputWrapper(AssemblyEnv("shoe_shelf", operation=1), HANDOVER, gamma=gamma)
    obs, info = env.reset(seed=seed)
    oracle = Oracle()
    oracle.reset(obs[:OBS_SIZE], info)
    done, got = False, []
    while not done:
        obs, reward, terminated, truncated, info = env.step(oracle.act(obs[:OBS_SIZE], info)[:3])
        got.append(reward)
        done = terminated or truncated
    assert success and info["is_success"] and len(got) == engaged_at
    assert info["handover_steps"] == len(rewards) - engaged_at > 100
    np.testing.assert_allclose(got[:-1], rewards[: engaged_at - 1])
    turn = np.array(rewards[engaged_at - 1 :])
    assert got[-1] == pytest.approx(float(np.sum(gamma ** np.arange(len(turn)) * turn)))


def test_the_search_box_keeps_a_wandering_policy_within_the_bound_of_its_target():
    """search_box = 1.5: a policy that pushes sideways every step stays within 1.5 x the perturbation
    bound of its believed target (up to 1 mm more: the flange overshoots the servo's target); without the
    box the same policy is centimetres off (the positive control). A negative box is refused."""
    from connector_envs.contract import OBS

    def farthest(inputs: PolicyInputs) -> float:
        env = PolicyInputWrapper(AssemblyEnv("shoe_shelf", operation=4, perturbation=0.005), inputs)
        obs, _ = env.reset(seed=9_001)
        far = 0.0
        for _ in range(60):
            obs, *_ = env.step(np.array([1.0, -1.0, -0.2], np.float32))
            far = max(far, float(np.abs(obs[OBS.believed_error][:2]).max()))
        return far

    assert farthest(PolicyInputs(controlled_axes=(0, 1, 2), search_box=1.5)) < 1.5 * 0.005 + 0.001
    assert farthest(PolicyInputs(controlled_axes=(0, 1, 2))) > 0.05
    with pytest.raises(ValueError, match="search_box"):
        PolicyInputs(search_box=-1.0)
