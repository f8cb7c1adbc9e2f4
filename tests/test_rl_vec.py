"""The ways to hold the training envs (``train --vec``): envs grouped in a process per core, and the
in-process one without SB3's deep copy of every info, give what SB3's ``DummyVecEnv`` gives, step by
step and env by env, and a training on them is the same training."""

from __future__ import annotations

import pytest

pytest.importorskip("stable_baselines3")

import numpy as np
import torch
from stable_baselines3.common.vec_env import DummyVecEnv

from connector_envs.rl.train import VEC_KINDS, _make_env, make_vec_env, train
from connector_envs.rl.vec import FreshInfoDummyVecEnv, GroupedSubprocVecEnv
from connector_envs.strategies.learned import PolicyInputs

N_ENVS = 5  # uneven over 2 workers: groups of 2 and 3


def _fns(budget: int = 12, seed: int = 0) -> list:
    """The plane's op 1 envs as training makes them, with a short budget so that episodes end and reset."""
    return [
        _make_env("Connector/Plane-v0", 1, seed, i, PolicyInputs(), {"insertion_budget": budget}, 0.99)
        for i in range(N_ENVS)
    ]


def _rollout(vec, steps: int = 30, seed: int = 7) -> list:
    rng = np.random.default_rng(0)
    vec.seed(seed)
    out = [(vec.reset(), [dict(i) for i in vec.reset_infos])]
    for _ in range(steps):
        obs, rewards, dones, infos = vec.step(rng.uniform(-1, 1, (vec.num_envs, 6)).astype(np.float32))
        out.append((obs, rewards, dones, infos))
    vec.close()
    return out


def _same(a: list, b: list) -> bool:
    if not (
        np.array_equal(a[0][0], b[0][0])
        and [i["operation"] for i in a[0][1]] == [i["operation"] for i in b[0][1]]
    ):
        return False
    for (oa, ra, da, ia), (ob, rb, db, ib) in zip(a[1:], b[1:], strict=True):
        if not (np.array_equal(oa, ob) and np.array_equal(ra, rb) and np.array_equal(da, db)):
            return False
        for x, y in zip(ia, ib, strict=True):
            if set(x) != set(y) or x["translation_error"] != y["translation_error"]:
                return False
            if ("terminal_observation" in x) and not np.array_equal(
                x["terminal_observation"], y["terminal_observation"]
            ):
                return False
    return True


def test_grouped_and_fresh_info_envs_step_exactly_as_sb3s_dummy_vec_env():
    reference = _rollout(DummyVecEnv(_fns()))
    assert sum(int(d.sum()) for _, _, d, _ in reference[1:]) >= N_ENVS * 2  # episodes ended and reset
    assert any("terminal_observation" in i for _, _, _, infos in reference[1:] for i in infos)
    assert _same(reference, _rollout(FreshInfoDummyVecEnv(_fns())))
    assert _same(reference, _rollout(GroupedSubprocVecEnv(_fns(), workers=2)))  # one group in this process
    assert _same(reference, _rollout(GroupedSubprocVecEnv(_fns(), workers=2, local_group=False)))
    # positive control: another seed of the reset is another rollout, which the comparison sees
    assert not _same(reference, _rollout(GroupedSubprocVecEnv(_fns(), workers=2), seed=8))


def test_the_fresh_info_env_hands_out_new_infos_every_step():
    vec = FreshInfoDummyVecEnv(_fns())
    vec.reset()
    first = vec.step(np.zeros((N_ENVS, 6), np.float32))[3]
    second = vec.step(np.zeros((N_ENVS, 6), np.float32))[3]
    assert all(a is not b for a, b in zip(first, second, strict=True))  # what the deep copy protected
    vec.close()


@pytest.mark.parametrize("local_group", [True, False])
def test_the_grouped_envs_attributes_and_methods_reach_the_envs_named(local_group):
    vec = GroupedSubprocVecEnv(_fns(), workers=2, local_group=local_group)
    try:
        vec.env_method("set_perturbation", 0.004, indices=[1, 3])  # one env in each group
        assert vec.get_attr("perturbation") == [0.003, 0.004, 0.003, 0.004, 0.003]
        assert vec.get_attr("perturbation", indices=[3, 4]) == [0.004, 0.003]
        vec.set_attr("marker", "x", indices=2)
        assert vec.get_attr("marker", indices=[2]) == ["x"]
        assert vec.env_is_wrapped(DummyVecEnv) == [False] * N_ENVS
    finally:
        vec.close()
    with pytest.raises(ValueError, match="valid: dummy, grouped, subproc"):
        make_vec_env("Connector/Plane-v0", 1, 2, 0, vec="threads")
    assert VEC_KINDS == ("dummy", "grouped", "subproc")


def test_a_training_on_grouped_envs_is_the_same_training(tmp_path):
    config = tmp_path / "small.yml"
    config.write_text(
        "ppo:\n  default:\n    policy: MlpPolicy\n    n_envs: 4\n    n_steps: 32\n    batch_size: 64\n"
    )
    weights = {}
    for name, vec, seed in (("dummy", "dummy", 0), ("grouped", "grouped", 0), ("other seed", "dummy", 1)):
        model = train(
            "Connector/Plane-v0",
            1,
            hyperparams=config,
            steps=256,
            seed=seed,
            out=tmp_path / name.replace(" ", "_"),
            eval_freq=10**6,
            vec=vec,
            progress=False,
        )
        from stable_baselines3 import PPO

        weights[name] = PPO.load(model, device="cpu").policy.state_dict()

    def same(a: str, b: str) -> bool:
        return weights[a].keys() == weights[b].keys() and all(
            torch.equal(weights[a][k], weights[b][k]) for k in weights[a]
        )

    assert same("dummy", "grouped")
    assert not same("dummy", "other seed")  # positive control: the weights do tell trainings apart
