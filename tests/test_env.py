"""The simulation: Gymnasium API, determinism, weld and screw mechanics, honest difficulty, bad input."""

from __future__ import annotations

import warnings

import gymnasium as gym
import mujoco
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from stable_baselines3.common.env_checker import check_env as sb3_check_env

import connector_envs
from connector_envs.contract import MAX_TRANSLATION, OBS, screw_engaged
from connector_envs.env import AssemblyEnv, NoDisplayError
from connector_envs.mechanics import ENGAGE_FORCE, State, lip_force
from connector_envs.model import thread_capture
from connector_envs.protocol import PROTOCOLS
from connector_envs.strategies import BelievedTarget, HideGroundTruth, Oracle, run_episode
from connector_envs.task import TASKS, load_task
from connector_envs.welds import body_pose

IDS = list(connector_envs.ENV_IDS)


@pytest.mark.parametrize("env_id", IDS)
@pytest.mark.parametrize("operation", [None, 0], ids=["full", "op0"])
def test_gymnasium_and_sb3_checkers_pass_without_warnings(env_id, operation):
    env = gym.make(env_id, operation=operation)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env.unwrapped, skip_render_check=True)  # "human" needs a display; rgb_array is tested below
        sb3_check_env(env.unwrapped)


def test_registered_step_limits_match_the_graphs():
    expected = {"chair": 17 * 400 + 5 * 600, "shoe_shelf": 3 * 400 + 8 * 600, "plane": 12 * 400}
    for env_id, task in connector_envs.ENV_IDS.items():
        ops = load_task(task).graph.operations()
        steps = sum(600 if o.type == "screw" else 400 for o in ops)
        assert steps == expected.get(task, 8 * 400)  # Table 2's operation counts
        env = gym.make(env_id)
        assert env.spec.max_episode_steps == steps == env.unwrapped.max_episode_steps
        env.close()


def test_a_single_operations_time_limit_is_its_own_budget():
    # Wrappers that read the spec (sb3-contrib's TimeFeatureWrapper) see the episode's real length.
    for op, budget in ((0, 400), (4, 600)):  # shoe shelf: op 0 a mortise-tenon, op 4 a screw
        env = gym.make("Connector/ShoeShelf-v0", operation=op)
        assert env.unwrapped.current_operation.stage == ("fastening" if budget == 600 else "insertion")
        assert env.spec.max_episode_steps == budget
        env.reset(seed=0)
        steps, terminated, truncated = 0, False, False
        while not (terminated or truncated) and steps <= budget:
            _, _, terminated, truncated, info = env.step(np.zeros(env.action_space.shape, np.float32))
            steps += 1
        assert truncated and steps == budget == info["step_budget"]  # the zero action never succeeds
        env.close()
    env = gym.make("Connector/ShoeShelf-v0", operation=0, insertion_budget=50)
    assert env.spec.max_episode_steps == 50  # a changed budget is the limit too
    env = gym.make("Connector/ShoeShelf-v0", operation=0, max_episode_steps=20)
    assert env.spec.max_episode_steps == 20  # make's own argument still wins when it is shorter
    # A longer one cannot lengthen the episode (Gymnasium's make hides it from the env, so the env cannot
    # refuse it): the env truncates at its own budget and says so in the info, as docs/env.md tells.
    env = gym.make("Connector/ShoeShelf-v0", operation=0, insertion_budget=30, max_episode_steps=100)
    env.reset(seed=0)
    steps, truncated = 0, False
    while not truncated and steps < 100:
        *_, truncated, info = env.step(np.zeros(6, np.float32))
        steps += 1
    assert steps == 30 == info["step_budget"]


def test_depth_array_and_cameras_like_gymnasiums_mujoco_envs():
    env = gym.make("Connector/Plane-v0", render_mode="depth_array", width=64, height=48)
    env.reset(seed=0)
    depth = env.render()
    assert depth.shape == (48, 64) and depth.dtype == np.float32
    assert 0.05 < float(np.median(depth)) < 5 and depth.std() > 1e-3  # metres, a scene with relief
    env.close()
    free = gym.make("Connector/Plane-v0", render_mode="rgb_array", width=64, height=48, camera_id=-1)
    track = gym.make("Connector/Plane-v0", render_mode="rgb_array", width=64, height=48, camera_name="track")
    free.reset(seed=0), track.reset(seed=0)
    assert not np.array_equal(free.render(), track.render())  # two viewpoints (positive control below)
    same = gym.make("Connector/Plane-v0", render_mode="rgb_array", width=64, height=48)
    same.reset(seed=0)
    assert np.array_equal(same.render(), track.render())  # "track" is the default
    with pytest.raises(ValueError, match="this model's cameras: track"):
        AssemblyEnv("plane", camera_name="top")
    with pytest.raises(ValueError, match="camera_id must be -1"):
        AssemblyEnv("plane", camera_id=7)
    with pytest.raises(ValueError, match="not both"):
        AssemblyEnv("plane", camera_id=0, camera_name="track")
    with pytest.raises(ValueError, match="width"):
        AssemblyEnv("plane", width=0)


def test_human_rendering_without_a_display_is_a_python_error_with_advice(monkeypatch):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    with pytest.raises(NoDisplayError, match="rgb_array"):
        gym.make("Connector/Plane-v0", render_mode="human")
    env = gym.make("Connector/Plane-v0", operation=0)
    assert env.unwrapped.metadata["render_modes"] == ["rgb_array", "depth_array"]
    check_env(env.unwrapped)  # Gymnasium's checker with its defaults tries every listed mode
    # positive control: with a display set, "human" is listed (the viewer is not opened here)
    monkeypatch.setenv("DISPLAY", ":99")
    assert "human" in gym.make("Connector/Plane-v0", operation=0).unwrapped.metadata["render_modes"]


def test_rgb_array_render():
    env = gym.make("Connector/Plane-v0", render_mode="rgb_array", width=160, height=120)
    env.reset(seed=0)
    img = env.render()
    assert img.shape == (120, 160, 3) and img.dtype == np.uint8 and img.std() > 5
    env.close()


def test_same_seed_same_rollout():
    def rollout():
        env = AssemblyEnv("chair", operation=3)
        env.action_space.seed(7)
        obs, _ = env.reset(seed=11)
        out = [obs]
        for _ in range(50):
            obs, *_ = env.step(env.action_space.sample())
            out.append(obs)
        return np.array(out)

    np.testing.assert_array_equal(rollout(), rollout())


@pytest.mark.parametrize("task", TASKS)
def test_random_actions_raise_no_mujoco_warning(task):
    env = AssemblyEnv(task)  # full task, 2 s of random actions
    env.action_space.seed(0)
    env.reset(seed=0)
    for _ in range(40):
        *_, info = env.step(env.action_space.sample())
        assert not info["sim_unstable"]
    assert env.data.warning.number.sum() == 0


# ---- welds hold --------------------------------------------------------------------------------------


def _load_test(env, body, partner, force, torque, seconds=1.0):
    """Free ``body`` from its fixture, push it with a constant wrench; return its largest displacement (m)
    relative to ``partner`` and its largest rotation (rad)."""
    idx, m, d = env.index, env.model, env.data
    d.eq_active[idx.fixture[body]] = 0
    d.eq_active[idx.grasp[env.ground_truth().held_body]] = 0
    mujoco.mj_forward(m, d)
    b, p = idx.bodies[body], idx.bodies[partner]
    rel0 = body_pose(d, p).inverse().compose(body_pose(d, b))
    d.xfrc_applied[b, :3], d.xfrc_applied[b, 3:] = force, torque
    worst_t = worst_r = 0.0
    for _ in range(int(seconds / m.opt.timestep)):
        mujoco.mj_step(m, d)
        rel = body_pose(d, p).inverse().compose(body_pose(d, b))
        worst_t = max(worst_t, float(np.linalg.norm(rel.t - rel0.t)))
        worst_r = max(worst_r, float(np.arccos(np.clip((np.trace(rel.R @ rel0.R.T) - 1) / 2, -1, 1))))
    return worst_t, worst_r


# (task, loaded body, partner, bodies also freed from their fixture, connection welds switched off)
LOAD_CASES = {
    "mortise-tenon": (
        "shoe_shelf",
        "side_left",
        "shelf_bottom",
        ["shelf_top", "sc1", "sc2", "sc3", "sc4"],
        [
            ("shelf_top", "side_left"),
            ("sc1", "side_left"),
            ("sc2", "side_left"),
            ("sc3", "side_left"),
            ("sc4", "side_left"),
        ],
    ),
    "dowel": (
        "chair",
        "backrest",
        "side_frame_left",
        ["dw1", "dw2", "dw7", "dw8", "side_frame_right"],
        [("dw7", "backrest"), ("dw8", "backrest"), ("backrest", "side_frame_right")],
    ),
    "screw": (
        "shoe_shelf",
        "shelf_bottom",
        "side_left",
        ["sc1", "sc2", "side_right", "sc5", "sc6"],
        [("shelf_bottom", "side_right"), ("sc5", "shelf_bottom"), ("sc6", "shelf_bottom")],
    ),
}


@pytest.mark.parametrize("case", list(LOAD_CASES))
def test_fastened_joint_holds_under_20N_and_1Nm(case):
    task, body, partner, freed, cut = LOAD_CASES[case]
    last = len(load_task(task).graph.operations()) - 1  # all else fastened, on fixture welds to free them
    env = AssemblyEnv(task, operation=last, fixture="weld")
    env.reset(seed=0)
    for b in freed:
        env.data.eq_active[env.index.fixture[b]] = 0
    for pair in cut:
        env.data.eq_active[env.index.pair_weld[frozenset(pair)]] = 0
    axis = env.data.xmat[env.index.bodies[body]].reshape(3, 3)[:, 0]
    moved, turned = _load_test(env, body, partner, force=20.0 * axis, torque=1.0 * axis)
    assert moved < 0.2e-3, f"moved {moved * 1000:.3f} mm"
    assert turned < 0.002


def test_weld_formed_by_the_mechanics_holds():
    env = AssemblyEnv("shoe_shelf", operation=0)  # a side panel onto a shelf's tenons, welded when seated
    _, info = run_episode(env, Oracle(), seed=3)
    assert info["is_success"] and info["connections"] == {"mt1": "fastened", "mt2": "fastened"}
    moved, _ = _load_test(
        env, "side_left", "shelf_bottom", force=np.array([0.0, 0.0, 20.0]), torque=np.array([0.0, 0.0, 1.0])
    )
    assert moved < 0.2e-3


# ---- screws -----------------------------------------------------------------------------------------


def _engage(env, seed=0):
    policy = Oracle()
    obs, info = env.reset(seed=seed)
    for _ in range(200):
        if screw_engaged(obs):
            return obs, info
        obs, _, _, _, info = env.step(policy.act(obs, info))
    raise AssertionError("the screw never engaged")


def _servo_tip(env, obs, info, dx, dy, height, steps):
    """Hold the screw's tip ``height`` (m) above its pilot hole's mouth (below it when negative), ``dx``, ``dy``
    off its axis, for ``steps`` control steps (privileged servo on the true attachment error); the engaged
    flag of every step, the largest wrist or lip force, and whether the screw touched anything."""
    plan = env._plan(env._k)
    slot, out = env.index.slots[plan.screw], np.zeros(6)
    want = np.array([dx, dy, plan.screw_tip + height])
    flags, force, touched = [], 0.0, False
    for _ in range(steps):
        error = np.asarray(info["held_attachment_error"], dtype=float)
        a = np.zeros(6)
        a[:3] = np.clip(-0.5 * (error - want) / MAX_TRANSLATION, -0.25, 0.25)  # slow: no overshoot
        obs, _, terminated, truncated, info = env.step(a)
        assert not (terminated or truncated)
        flags.append(screw_engaged(obs))
        force = max(force, float(np.linalg.norm(obs[OBS.force])), lip_force(env.model, env.data, slot, out))
        geoms = env.data.contact.geom[: env.data.ncon]
        touched = touched or bool(np.isin(geoms, env.index.geoms[plan.screw]).any())
    return obs, info, flags, force, touched


def test_a_screw_hovering_over_its_pilot_hole_never_catches():
    env = AssemblyEnv("shoe_shelf", operation=1)
    obs, info = env.reset(seed=0)
    obs, info, *_ = _servo_tip(env, obs, info, 0.0, 0.0, 1e-3, 120)  # down to 1 mm above the mouth
    flags = []
    for dx, dy in [(0.0, 0.0), (0.2e-3, 0.0), (0.0, -0.3e-3), (0.1e-3, 0.1e-3)]:  # on axis and within capture
        for height in (0.3e-3, 0.1e-3):  # just above the mouth: nothing touched
            obs, info, f, _, touched = _servo_tip(env, obs, info, dx, dy, height, 25)
            flags += f
            assert not touched  # hovering
    assert not any(flags)
    # positive control: the same servo pressing the tip into the mouth on axis makes the thread catch
    obs, info, f, force, touched = _servo_tip(env, obs, info, 0.0, 0.0, -1.5e-3, 25)
    assert any(f) and touched and force > ENGAGE_FORCE


def test_a_screw_pressed_beside_the_mouth_does_not_catch():
    # beyond the chamfer's reach (0.36 mm for the 4 mm screw) its tip lands on the lip's rim, not in it
    assert thread_capture(0.004) == pytest.approx(0.36e-3)
    env = AssemblyEnv("shoe_shelf", operation=1)
    obs, info = env.reset(seed=0)
    obs, info, *_ = _servo_tip(env, obs, info, 0.8e-3, 0.0, 0.3e-3, 120)
    obs, info, flags, force, _ = _servo_tip(env, obs, info, 0.8e-3, 0.0, -1.5e-3, 40)
    assert force > ENGAGE_FORCE  # pressed hard (positive control: it did touch)
    assert not any(flags)


def test_screw_pushed_without_turning_does_not_advance():
    env = AssemblyEnv("shoe_shelf", operation=1)
    _engage(env)
    slot = env.index.slots["sc1"]
    start = env.data.qpos[slot.slide_qadr]
    screw = env.index.bodies["sc1"]
    z0 = env.data.xpos[screw, 2]
    for _ in range(100):  # 5 s of full downward push, no yaw
        *_, info = env.step(np.array([0, 0, -1.0, 0, 0, 0]))
        assert info["connections"]["sc1"] == "engaged"
    assert abs(env.data.qpos[slot.slide_qadr] - start) < 0.02e-3
    assert z0 - env.data.xpos[screw, 2] < 0.05e-3
    assert info["screw_progress"] < 0.002


@pytest.mark.parametrize("turns", [1, 3])
def test_screw_advances_one_pitch_per_turn(turns):
    env = AssemblyEnv("shoe_shelf", operation=1)
    _engage(env)
    pitch = 0.0018
    screw = env.index.bodies["sc1"]
    z0 = env.data.xpos[screw, 2]
    steps = 60 * turns
    yaw = -(2 * np.pi * turns / steps) / 0.3
    for _ in range(steps):
        descend = -(0.3 * abs(yaw) * pitch / (2 * np.pi)) / 0.002 - 0.1
        env.step(np.array([0, 0, descend, 0, 0, yaw]))
    for _ in range(5):
        env.step(np.array([0, 0, -0.1, 0, 0, 0]))
    advance = z0 - env.data.xpos[screw, 2]
    assert advance == pytest.approx(turns * pitch, rel=0.05)


def test_a_screw_backed_out_past_the_thread_start_is_free_again():
    env = AssemblyEnv("shoe_shelf", operation=1)
    _engage(env)
    screw = env.index.bodies["sc1"]
    z0 = env.data.xpos[screw, 2]
    states = []
    # one pitch per turn at the full yaw of 0.3 rad per step, and a light pull (the press that made the thread
    # catch left the gripper's servo target below the screw: pressing on, a freed screw would catch again)
    rise = (0.3 * 0.0018 / (2 * np.pi)) / 0.002 + 0.1
    for _ in range(40):  # counter-clockwise, rising at the pitch: backing out
        *_, info = env.step(np.array([0, 0, rise, 0, 0, 1.0]))
        states.append(info["connections"]["sc1"])
    assert states[0] == "engaged"  # positive control: still in the thread at first
    assert states[-1] == "free" and info["screw_progress"] == 0.0
    assert states.index("free") < 30 and set(states[states.index("free") :]) == {"free"}  # and stays free
    assert env.data.xpos[screw, 2] > z0 + 0.0018  # it came out by more than a pitch


def test_over_turning_a_fastened_screw_changes_nothing():
    env = AssemblyEnv("chair", operation=17)
    policy = Oracle()
    obs, info = env.reset(seed=0)
    for _ in range(600):
        obs, _, terminated, truncated, info = env.step(policy.act(obs, info))
        if terminated or truncated:
            break
    assert terminated and info["is_success"]
    screw = env.index.bodies[env.ground_truth().held_body]
    before = body_pose(env.data, screw)
    for _ in range(40):  # keep turning and pushing after it is home
        env._ended = (
            False  # the episode ended there (a step now is refused): the physics goes on for this test
        )
        env.step(np.array([0, 0, -0.5, 0, 0, -1.0]))
    after = body_pose(env.data, screw)
    assert np.linalg.norm(after.t - before.t) < 0.02e-3
    assert env.outcome().success and env.outcome().fastened


# ---- the task measures search ----------------------------------------------------------------------


def _success_rate(task, policy, seeds, **env_kwargs):
    results = []
    for k in range(len(load_task(task).graph.operations())):
        env = AssemblyEnv(task, operation=k, **env_kwargs)
        for seed in seeds:
            _, info = run_episode(env, policy, seed)
            results.append(info["is_success"])
            if info["is_success"]:  # mated sites coincide once fastened
                assert np.linalg.norm(info["held_attachment_error"]) < 0.2e-3
    return float(np.mean(results))


@pytest.mark.parametrize("task", TASKS)
def test_oracle_completes_every_operation(task):
    assert _success_rate(task, Oracle(), seeds=range(2)) >= 0.95


def _blind_rates(tasks, seeds, perturbation, **budgets):
    """Success of the compliant straight push per connection type; a screw that engaged counts as a
    success too (with a short budget an engaged screw has no time to be driven home)."""
    rates: dict[str, list[bool]] = {}
    for task in tasks:
        for op in load_task(task).graph.operations():
            env = HideGroundTruth(AssemblyEnv(task, operation=op.index, perturbation=perturbation, **budgets))
            for seed in seeds:
                run_episode(env, BelievedTarget(), seed=seed)
                caught = op.type == "screw" and env.unwrapped.ground_truth().connections[op.instances[0]] > 0
                rates.setdefault(op.type, []).append(env.unwrapped.outcome().success or bool(caught))
    return {t: float(np.mean(v)) for t, v in rates.items()}


@pytest.mark.parametrize("task", TASKS)
def test_a_blind_push_fails_at_3_mm(task):
    # Short budgets: the push is down in 20 steps (a screw's thread catches by then, or never).
    rates = _blind_rates([task], range(2), 0.003, insertion_budget=60, screw_budget=120)
    assert all(r <= 0.25 for r in rates.values()), rates


@pytest.mark.parametrize(("task", "operation"), [("plane", 9), ("plane", 1), ("shoe_shelf", 1)])
def test_a_blind_push_succeeds_without_an_offset(task, operation):
    # positive control of the one above: with nothing to search for, the same push mates every type
    env = HideGroundTruth(AssemblyEnv(task, operation=operation, perturbation=0.0))
    run_episode(env, BelievedTarget(), seed=0)
    assert env.unwrapped.outcome().success
    if env.unwrapped.current_operation.type == "screw":  # and the short-budget check sees the thread catch
        env = HideGroundTruth(AssemblyEnv(task, operation=operation, perturbation=0.0, screw_budget=120))
        run_episode(env, BelievedTarget(), seed=0)
        assert env.unwrapped.ground_truth().connections[env.unwrapped.current_operation.instances[0]] > 0


@pytest.mark.slow
@pytest.mark.parametrize("level", list(PROTOCOLS))
def test_a_blind_push_fails_at_every_level_and_succeeds_at_0_on_every_operation(level):
    # 60 steps take the push 3 cm down, enough to mate when aligned; a screw needs its full budget to drive
    protocol = PROTOCOLS[level]
    settings = {k: v for k, v in protocol.settings().items() if k != "perturbation"}
    settings["insertion_budget"] = min(60, protocol.insertion_budget)
    assert all(r <= 0.25 for r in _blind_rates(TASKS, range(5), protocol.perturbation, **settings).values())
    # positive control: with nothing hidden (no offset, no spin) the same push mates every type
    settings["rotation_perturbation"] = 0.0
    assert all(r == 1.0 for r in _blind_rates(TASKS, range(2), 0.0, **settings).values())


def test_full_task_walks_through_every_operation_with_the_oracle():
    env = AssemblyEnv("lego_figure")
    policy = Oracle()
    obs, info = env.reset(seed=0)
    seen = set()
    for _ in range(2000):
        seen.add(info["operation"])
        obs, _, terminated, truncated, info = env.step(policy.act(obs, info))
        if terminated or truncated:
            break
    assert terminated and not truncated
    assert seen == set(range(8))
    assert all(info["operation_success"].values()) and len(info["operation_success"]) == 8


@pytest.mark.parametrize(
    "vector", [gym.vector.SyncVectorEnv, gym.vector.AsyncVectorEnv], ids=["sync", "async"]
)
def test_connections_form_in_every_copy_of_a_vector_env(vector):
    envs = vector([lambda: AssemblyEnv("plane", operation=0) for _ in range(2)])
    policy = Oracle()
    obs, info = envs.reset(seed=[5, 6])
    fastened = np.zeros(2, dtype=bool)
    for _ in range(100):
        actions = np.stack(
            [
                policy.act(
                    obs[i],
                    {k: info[k][i] for k in ("held_attachment_error", "held_rotation_error", "screw_pitch")},
                )
                for i in range(2)
            ]
        )
        obs, _, terminated, _, info = envs.step(actions)
        fastened |= terminated & info.get("is_success", np.zeros(2, dtype=bool))
        if fastened.all():
            break
    envs.close()
    assert fastened.all()


def test_reward_weights_change_the_reward_not_the_physics():
    """The dense default pays -1 per cm; ``distance_weight=0, time_penalty`` only counts steps, and the
    oracle's success earns 2 (fastened) + 10 (success) at its last step either way."""

    def rollout(**kwargs):
        env = AssemblyEnv("plane", operation=1, **kwargs)
        policy, (obs, info) = Oracle(), env.reset(seed=3)
        rewards, terms, dists = [], [], []
        while True:
            obs, reward, terminated, truncated, info = env.step(policy.act(obs, info))
            rewards.append(reward)
            terms.append(info["reward_terms"])
            dists.append(env.ground_truth().attachment_distance)
            if terminated or truncated:
                return np.array(rewards), terms, np.array(dists), info

    dense, dense_terms, dists, dense_info = rollout()
    sparse, sparse_terms, dists2, sparse_info = rollout(distance_weight=0.0, time_penalty=0.05)
    np.testing.assert_array_equal(dists, dists2)  # same trajectory
    assert dense_info["is_success"] and sparse_info["is_success"] and dists[0] > 0.015
    np.testing.assert_allclose([t["dist"] for t in dense_terms], -100.0 * dists)
    assert all(t["time"] == 0.0 for t in dense_terms)
    assert all(t["dist"] == 0.0 and t["time"] == -0.05 for t in sparse_terms)
    np.testing.assert_allclose(sparse, [sum(t.values()) for t in sparse_terms])
    rotation = np.array([t["rotation"] for t in sparse_terms])
    np.testing.assert_allclose(sparse[:-1], -0.05 + rotation[:-1])
    assert sparse[-1] == pytest.approx(12.0 - 0.05 + rotation[-1])
    assert dense.sum() < sparse.sum() - 5  # the dense reward paid for the 2 cm descent (-1 per cm per step)


# ---- bad input ---------------------------------------------------------------------------------------


def test_bad_arguments_name_the_valid_choices():
    with pytest.raises(ValueError, match=r"\[0, 11\]"):
        AssemblyEnv("plane", operation=12)
    with pytest.raises(ValueError, match="chair"):
        AssemblyEnv("table")
    with pytest.raises(ValueError, match="perturbation"):
        AssemblyEnv("plane", perturbation=-0.001)
    with pytest.raises(ValueError, match="rgb_array"):
        AssemblyEnv("plane", render_mode="video")
    with pytest.raises(ValueError, match="time_penalty"):
        AssemblyEnv("plane", time_penalty=-1.0)
    with pytest.raises(ValueError, match="whole number"):
        AssemblyEnv("plane", control_frequency=33.0)


@pytest.mark.parametrize(
    ("name", "value"),
    [("perturbation", 1e300), ("distance_weight", 1e300), ("sensor_noise", 1e9), ("perturbation", "3 mm"),
     ("insertion_budget", 10**12), ("start_height", True)],
)  # fmt: skip
def test_huge_or_non_numeric_arguments_are_refused(name, value):
    with pytest.raises(ValueError, match=name):
        AssemblyEnv("plane", operation=1, **{name: value})


def test_a_curriculum_cannot_set_an_absurd_perturbation():
    env = AssemblyEnv("plane", operation=1)
    with pytest.raises(ValueError, match=r"perturbation must be a finite number >= 0 and <= 0.05"):
        env.set_perturbation(1e300)
    env.set_perturbation(0.005)  # positive control
    _, info = env.reset(seed=0)
    assert env.perturbation == 0.005 and np.abs(info["hidden_offset"]).max() <= 0.005


@pytest.mark.parametrize(
    "action",
    [np.zeros(6, dtype=complex), np.zeros(6, dtype=bool), np.array(["0"] * 6), np.array([None] * 6)],
    ids=["complex", "bool", "str", "object"],
)
def test_actions_that_are_not_real_numbers_are_refused(action):
    env = AssemblyEnv("plane", operation=0)
    env.reset(seed=0)
    with pytest.raises(TypeError, match="real numbers"):
        env.step(action)
    env.step(np.zeros(6, dtype=np.int64))  # positive control: ints and floats are actions
    env.step(np.zeros(6, dtype=np.float32))


def test_reset_refuses_options_it_would_ignore():
    env = AssemblyEnv("plane", operation=0)
    with pytest.raises(ValueError, match=r"takes no options, got \['perturbation'\].*set_perturbation"):
        env.reset(options={"perturbation": 0.001})
    with pytest.raises(TypeError, match="dict or None"):
        env.reset(options="x")
    env.reset(options={})  # positive control: Gymnasium's checker passes an empty dict
    env.reset(options=None)


def test_stepping_on_after_the_episode_ended_is_refused():
    env = AssemblyEnv("plane", operation=0, insertion_budget=3)
    env.reset(seed=0)
    ended = [env.step(np.zeros(6))[3] for _ in range(3)]
    assert ended == [False, False, True]  # positive control: the budget truncated it
    with pytest.raises(RuntimeError, match=r"has ended.*reset"):
        env.step(np.zeros(6))
    env.reset(seed=1)
    env.step(np.zeros(6))  # a reset starts a new one


def test_nan_action_raises():
    env = AssemblyEnv("plane", operation=0)
    env.reset(seed=0)
    with pytest.raises(ValueError, match="finite"):
        env.step(np.array([np.nan, 0, 0, 0, 0, 0]))
    with pytest.raises(ValueError, match="shape"):
        env.step(np.zeros(5))


def test_unstable_simulation_truncates_and_reset_recovers():
    env = AssemblyEnv("plane", operation=0)
    env.reset(seed=0)
    env.data.qvel[env.index.dadr["spinner"]] = np.nan
    _, _, terminated, truncated, info = env.step(np.zeros(6))
    assert truncated and not terminated and info["sim_unstable"]
    obs, info = env.reset(seed=1)
    assert np.all(np.isfinite(obs)) and not info["sim_unstable"]
    obs, *_ = env.step(np.zeros(6))
    assert np.all(np.isfinite(obs))


def test_an_ejected_connector_truncates_as_a_simulator_fault():
    env = AssemblyEnv("chair", operation=0)  # a 1 g dowel in the gripper
    env.reset(seed=0)
    *_, info = env.step(np.zeros(6))
    assert not info["sim_unstable"] and info["sim_fault"] == ""  # positive control: an ordinary step
    env.data.eq_active[env.index.grasp["dw1"]] = 0
    a = env.index.dadr["dw1"]
    env.data.qvel[a : a + 3] = [8.0, 0.0, 0.0]  # the ejection speed measured at the chair's backrest
    _, _, terminated, truncated, info = env.step(np.zeros(6))
    assert truncated and not terminated and info["sim_unstable"]
    assert info["sim_fault"].startswith("body dw1 moves at")
    outcome = env.outcome()
    assert not outcome.success and outcome.sim_fault == info["sim_fault"]


def test_a_part_deep_inside_another_is_a_simulator_fault():
    from connector_envs.faults import MAX_PENETRATION, detect_fault

    env = AssemblyEnv("plane", operation=0)
    env.reset(seed=0)
    m, d = env.model, env.data
    assert detect_fault(m, d, env.index, int(d.warning.number.sum())) == ""
    held = env.ground_truth().held_body
    a = env.index.qadr[held]
    d.qpos[a + 2] -= 0.02 + 0.004  # the start lift, then 4 mm into the fuselage
    mujoco.mj_forward(m, d)
    reason = detect_fault(m, d, env.index, int(d.warning.number.sum()))
    assert reason.startswith("contact") and float(reason.split()[4]) > MAX_PENETRATION * 1e3


def test_connection_states_are_reported():
    env = AssemblyEnv("shoe_shelf", operation=1)
    _, info = env.reset(seed=0)
    assert info["connections"] == {"sc1": "free"}
    assert info["all_connections"][0] == {"mt1": "fastened", "mt2": "fastened"}  # done before operation 1
    assert set(info["all_connections"]) == set(range(11))
    _engage(env)
    assert env.ground_truth().connections == {"sc1": State.ENGAGED}


def test_a_single_operation_scene_holds_only_what_the_operation_touches():
    task = load_task("chair")
    op = task.graph.operations()[16]  # the seat: late in the chair, most bodies elsewhere
    env = AssemblyEnv(task, operation=16)
    assert set(env.index.bodies) == {*op.fixed, *op.held}
    full = AssemblyEnv(task)
    assert len(full.index.bodies) > len(env.index.bodies)
    assert env.model.nv < full.model.nv and env.model.ngeom < full.model.ngeom
    # the earlier operations are still fastened as designed: the oracle seats the part on the real component
    _, info = run_episode(env, Oracle(), seed=3)
    assert env.outcome().success and all(info["operation_success"][k] for k in range(16))
    assert env.model.opt.jacobian == mujoco.mjtJacobian.mjJAC_SPARSE


def test_build_model_rejects_unknown_bodies_and_names_the_valid_ones():
    from connector_envs.gripper import FloatingGripper, GripperConfig
    from connector_envs.model import build_model

    with pytest.raises(KeyError, match=r"valid: .*side_frame_left"):
        build_model(load_task("chair"), FloatingGripper(GripperConfig()), bodies=["side_frame_left", "nope"])


@pytest.mark.parametrize(("task", "operation"), [("chair", 17), ("plane", 9)])
def test_a_static_fixed_component_sits_where_the_welded_one_does(task, operation):
    static, welded = (AssemblyEnv(task, operation=operation, fixture=f) for f in ("static", "weld"))
    fixed = static.current_operation.fixed
    assert set(static.index.static) == set(fixed) and not welded.index.static
    assert static.model.nv < welded.model.nv
    for env in (static, welded):
        env.reset(seed=5)
    for b in fixed:
        a, w = body_pose(static.data, static.index.bodies[b]), body_pose(welded.data, welded.index.bodies[b])
        assert np.allclose(a.t, w.t, atol=1e-9) and np.allclose(a.R, w.R, atol=1e-9)
    assert np.allclose(static.ground_truth().hidden_offset, welded.ground_truth().hidden_offset)
    for env in (static, welded):
        run_episode(env, Oracle(), seed=5)
        assert env.outcome().success


def test_an_unknown_fixture_is_refused_with_the_valid_ones():
    with pytest.raises(ValueError, match="static"):
        AssemblyEnv("plane", operation=0, fixture="glue")


def test_step_before_reset_says_so():
    env = AssemblyEnv("plane", operation=0)
    with pytest.raises(RuntimeError, match=r"reset\(\) before step\(\)"):
        env.step(np.zeros(6))
    env.reset(seed=0)
    env.step(np.zeros(6))  # positive control


def test_the_episodes_state_exists_from_construction_and_its_readers_say_when_there_is_no_episode():
    env = AssemblyEnv("plane", operation=0)
    made = set(vars(env))
    assert env.operations_completed() == 0  # nothing has succeeded yet (it raised KeyError before)
    for read in (env.outcome, env.ground_truth):
        with pytest.raises(RuntimeError, match=rf"reset\(\) before {read.__name__}\(\)"):
            read()
    env.reset(seed=0)
    env.step(np.zeros(6))
    # reset and step make no attribute __init__ did not (Gymnasium's seeding makes its own)
    assert set(vars(env)) - {"_np_random", "_np_random_seed"} == made
    assert env.outcome().operation_type == env.current_operation.type  # positive control
    assert env.ground_truth().operation == 0


def test_budgets_take_numpy_ints_and_refuse_booleans():
    env = AssemblyEnv("plane", operation=0, insertion_budget=np.int64(50))
    assert env.config.insertion_budget == 50 and type(env.config.insertion_budget) is int
    with pytest.raises(ValueError, match="insertion_budget must be a positive int"):
        AssemblyEnv("plane", operation=0, insertion_budget=True)


def test_a_task_folder_path_is_a_task(tmp_path):
    import shutil
    from pathlib import Path

    from connector_envs.build_assets import write_manifest
    from connector_envs.resources import assets_dir, graphs_dir

    folder = tmp_path / "plane"
    shutil.copytree(assets_dir() / "plane", folder)
    shutil.copy(graphs_dir() / "plane.json", folder / "graph.json")
    write_manifest(folder, folder / "graph.json")
    for task in (Path(folder), str(folder)):
        assert AssemblyEnv(task, operation=0).task.name == "plane"
    with pytest.raises(ValueError, match="valid tasks"):
        AssemblyEnv(str(tmp_path / "nowhere"))
