"""The protocol measures search: no observation before contact carries the hidden offset (a linear
decoder learns nothing from it, with a positive control that sees the truth), and screw engagement moves
the gripper by no more than the engage tolerance."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from connector_envs.env import AssemblyEnv
from connector_envs.model import thread_capture
from connector_envs.protocol import PROTOCOLS
from connector_envs.registry import TASKS
from connector_envs.strategies import Oracle
from connector_envs.task import load_task

TRAIN_SEEDS = range(60)
TEST_SEEDS = range(5000, 5040)  # held out, below the leaderboard's seeds
STEPS = 5


def _one_operation_per_type(task: str) -> list[tuple[str, int]]:
    ops = load_task(task).graph.operations()
    return [(task, next(o.index for o in ops if o.type == t)) for t in sorted({o.type for o in ops})]


ALL_TYPES = [case for task in TASKS for case in _one_operation_per_type(task)]
SAMPLE = [("plane", 9), ("plane", 1), ("shoe_shelf", 1)]  # mortise-tenon, dowel, screw


#: A scripted approach that moves sideways and down (1 mm each in all) and tilts, and stays clear of the
#: fixed part for STEPS steps: a dowel's end starts 5 mm above its hole, 2 mm when the fixed part is 3 mm
#: higher than believed, and the chair seat is lowered between legs 4 mm away (a turn about the vertical
#: would swing its corners into them).
APPROACH = np.array([0.1, -0.1, -0.1, 0.1, -0.1, 0.0])


def _approach(env: AssemblyEnv, seed: int, truth: bool = False) -> tuple[np.ndarray, np.ndarray] | None:
    """The first STEPS observations of a contact-free approach (features) and the hidden offset (with the
    hidden spin when the protocol has one); None if the approach touched something (it is not before
    contact: the chair's seat between side frames that a spin turned closer)."""
    obs, info = env.reset(seed=seed)
    features = []
    for _ in range(STEPS):
        obs, _, _, _, info = env.step(APPROACH)
        if env.data.ncon:
            return None
        features.append(obs)
        if truth:
            features.append(np.asarray(info["held_attachment_error"], dtype=np.float32))
            if env.rotation_perturbation:  # the spin shows in the held component's orientation error
                features.append(np.asarray(info["held_rotation_error"], dtype=np.float32))
    hidden = info["hidden_offset"]
    if env.rotation_perturbation:  # and the spin, where the protocol has one
        hidden = np.append(hidden, info["hidden_spin"])
    return np.concatenate(features), hidden


def _held_out_r2(
    task: str, operation: int, truth: bool = False, protocol: str = "paper", robot: str = "floating"
) -> np.ndarray:
    """R^2 per offset axis of a ridge decoder fitted on TRAIN_SEEDS, on TEST_SEEDS (those whose approach
    stays contact-free: at least 90 % of each, so the check is not hollowed out)."""
    env = AssemblyEnv(task, operation=operation, protocol=protocol, robot=robot)
    train = [a for a in (_approach(env, s, truth) for s in TRAIN_SEEDS) if a is not None]
    test = [a for a in (_approach(env, s, truth) for s in TEST_SEEDS) if a is not None]
    assert len(train) >= 0.9 * len(TRAIN_SEEDS) and len(test) >= 0.9 * len(TEST_SEEDS), "the approach touched"
    X, Y = (np.array([t[i] for t in train], dtype=float) for i in (0, 1))
    Xt, Yt = (np.array([t[i] for t in test], dtype=float) for i in (0, 1))
    mu, sd = X.mean(0), X.std(0) + 1e-12
    Z, Zt = (X - mu) / sd, (Xt - mu) / sd
    W = np.linalg.solve(Z.T @ Z + 1e-3 * np.eye(Z.shape[1]), Z.T @ (Y - Y.mean(0)))
    pred = Zt @ W + Y.mean(0)
    return 1.0 - ((Yt - pred) ** 2).sum(0) / ((Yt - Yt.mean(0)) ** 2).sum(0)


@pytest.mark.parametrize(("task", "operation"), SAMPLE)
def test_the_offset_cannot_be_decoded_before_contact(task, operation):
    assert np.all(_held_out_r2(task, operation) < 0.2)


def test_the_offset_cannot_be_decoded_before_contact_with_the_arm():
    """The same decoder on the Panda's observations (its joint fields too): nothing before contact."""
    from connector_envs.arm import MissingArmModel, franka_folder

    try:
        franka_folder()
    except MissingArmModel:
        pytest.skip("needs the arm extra")
    for task, operation in SAMPLE:
        assert np.all(_held_out_r2(task, operation, robot="panda") < 0.2), (task, operation)
    # positive control: with the true attachment error beside them, the arm's observations decode it (R^2
    # 0.86-0.93: 37 features a step, not 23, for the same 60 training seeds)
    assert np.all(_held_out_r2("plane", 9, truth=True, robot="panda") > 0.8)


def test_the_decoder_finds_the_offset_when_it_is_observable():
    # positive control: the same decoder, shown the true attachment error as well, recovers the offset
    assert np.all(_held_out_r2("plane", 9, truth=True) > 0.9)


def test_the_decoder_finds_the_spin_when_it_is_observable():
    # positive control at the level with a hidden spin: shown the true errors, the decoder recovers the
    # offset and the spin (the last axis), so the check above at that level can fail
    r2 = _held_out_r2("lego_figure", 7, truth=True, protocol="perception")
    assert r2.shape == (4,) and np.all(r2 > 0.9)


@pytest.mark.slow
@pytest.mark.parametrize("robot", ["floating", "panda"])
@pytest.mark.parametrize("level", list(PROTOCOLS))
@pytest.mark.parametrize(("task", "operation"), ALL_TYPES)
def test_the_offset_cannot_be_decoded_before_contact_on_any_task(task, operation, level, robot):
    if robot == "panda":
        from connector_envs.arm import MissingArmModel, franka_folder

        try:
            franka_folder()
        except MissingArmModel:
            pytest.skip("needs the arm extra")
    assert np.all(_held_out_r2(task, operation, protocol=level, robot=robot) < 0.2)


def test_screw_engagement_moves_the_gripper_at_most_the_chamfers_reach(monkeypatch):
    env = AssemblyEnv("chair", operation=17)
    shifts = []
    original = env.gripper.shift

    def record(data, delta, axes=(0, 1, 2)):
        shifts.append(float(np.linalg.norm(np.asarray(delta)[list(axes)])))
        original(data, delta, axes)

    monkeypatch.setattr(env.gripper, "shift", record)
    for seed in range(5):
        obs, info = env.reset(seed=seed)
        for _ in range(200):
            obs, _, terminated, truncated, info = env.step(Oracle().act(obs, info))
            if info["connections"][env.ground_truth().held_body] != "free" or terminated or truncated:
                break
    assert len(shifts) == 5  # every episode engaged once (positive control: the recorder sees them)
    assert max(shifts) <= thread_capture(0.004) + 1e-12  # the chair's 4 mm screws


ALL_OPERATIONS = [(t, op.index) for t in TASKS for op in load_task(t).graph.operations()]


def _starts_in_contact(env: AssemblyEnv, seeds: range) -> list[int]:
    return [seed for seed in seeds if (env.reset(seed=seed), env.data.ncon)[1]]


@pytest.mark.parametrize(("task", "operation"), ALL_OPERATIONS)
def test_every_reset_is_legal(task, operation):
    assert _starts_in_contact(AssemblyEnv(task, operation=operation), range(100)) == []


SPUN = [level for level, p in PROTOCOLS.items() if p.rotation_perturbation]


@pytest.mark.slow
@pytest.mark.parametrize("level", SPUN)
@pytest.mark.parametrize(("task", "operation"), ALL_OPERATIONS)
def test_every_reset_is_legal_at_a_level_with_a_spin(task, operation, level):
    assert _starts_in_contact(AssemblyEnv(task, operation=operation, protocol=level), range(100)) == []


def test_a_spin_that_starts_in_contact_is_drawn_again(monkeypatch):
    # the chair's side frames turned into the seat lowered between them: drawn once, some starts are in
    # contact (the positive control); drawn again while in contact, none is, and the spin stays in bounds
    env = AssemblyEnv("chair", operation=16, protocol="perception")
    monkeypatch.setattr("connector_envs.env.SPIN_DRAWS", 1)
    assert _starts_in_contact(env, range(60)) != []
    monkeypatch.setattr("connector_envs.env.SPIN_DRAWS", 100)
    assert _starts_in_contact(env, range(60)) == []
    spins = [env.reset(seed=seed)[1]["hidden_spin"] for seed in range(60)]
    assert max(map(abs, spins)) <= env.rotation_perturbation and len(set(spins)) == 60


def _spun_points(env: AssemblyEnv, seed: int) -> float:
    """How far the hidden spin alone moves the fixed component's farthest collision point (m)."""
    _, info = env.reset(seed=seed)
    plan = env._plan(env._k)
    return abs(info["hidden_spin"]) * env._fixed_radius(plan, env._believed_target)


@pytest.mark.parametrize(("task", "operation"), [("chair", 2), ("plane", 11), ("lego_figure", 7)])
def test_the_spin_moves_no_point_farther_than_its_reach(task, operation):
    reach = PROTOCOLS["perception"].rotation_reach
    bounded = AssemblyEnv(task, operation=operation, protocol="perception")
    assert max(_spun_points(bounded, s) for s in range(30)) <= reach + 1e-9
    # positive control: the angle alone (5 degrees) moves the large parts' points much farther
    free = AssemblyEnv(task, operation=operation, protocol="perception", rotation_reach=0.0)
    moved = max(_spun_points(free, s) for s in range(30))
    assert moved > reach if task != "lego_figure" else moved <= reach  # a LEGO brick is smaller than that


def test_the_legality_check_sees_a_start_inside_a_part():
    # positive control: the held seat lowered 4 mm into the chair's frame is in contact
    env = AssemblyEnv("chair", operation=16)
    env.reset(seed=0)
    held = env.ground_truth().held_body
    env.data.qpos[env.index.qadr[held] + 2] -= 0.02 + 0.004
    mujoco.mj_forward(env.model, env.data)
    assert env.data.ncon > 0


def test_sensor_noise_is_seeded_sized_and_switchable():
    from connector_envs.contract import OBS, noise_std

    def first_obs(**kw):
        env = AssemblyEnv("plane", operation=9, **kw)
        return np.array([env.reset(seed=s)[0] for s in range(200)], dtype=float)

    noisy, again, exact = first_obs(), first_obs(), first_obs(sensor_noise=0.0)
    np.testing.assert_array_equal(noisy, again)  # seeded with the episode
    spread = (noisy - exact).std(axis=0)
    std = noise_std()
    wrench = list(range(OBS.force.start, OBS.torque.stop))
    np.testing.assert_allclose(spread[wrench], std[wrench], rtol=0.25)  # the published signal noise
    assert spread[OBS.screw_engaged] == 0.0 and np.all(spread[OBS.operation_type] == 0.0)  # flags exact
    assert np.all(exact == exact[0])  # without noise every start looks the same: nothing to decode
