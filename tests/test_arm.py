"""The Franka Panda embodiment (robot="panda"): every operation reachable inside the joint limits, the
oracle solves, the blind push fails, the push is bounded, screws turn through the spindle, nothing leaks
before contact, and the observation contract is the floating gripper's."""

from __future__ import annotations

import gymnasium as gym
import mujoco
import numpy as np
import pytest

import connector_envs
from connector_envs.arm import (
    APPROACHES,
    ARM_JOINTS,
    IDENTIFIED_INERTIALS,
    JOINT_LIMITS,
    JOINT_ZERO_SHIFT,
    NOMINAL_GRASP,
    TORQUE_LIMITS,
    MissingArmModel,
    franka_folder,
    franka_spec,
    nominal_posture,
)
from connector_envs.env import AssemblyEnv
from connector_envs.model import TABLE_TOP
from connector_envs.protocol import PROTOCOLS
from connector_envs.registry import TASKS, operation_count
from connector_envs.strategies.reference import BelievedTarget, Oracle

try:  # the arm extra: the Panda's model files (nothing of gymnasium-robotics is imported)
    franka_folder()
except MissingArmModel:
    pytest.skip("needs the arm extra (gymnasium-robotics)", allow_module_level=True)

OPERATIONS = [(t, k) for t in TASKS for k in range(operation_count(t))]


def _run(env, strategy, seed):
    obs, info = env.reset(seed=seed)
    strategy.reset(obs, info)
    done = False
    while not done:
        obs, _, terminated, truncated, info = env.step(strategy.act(obs, info))
        done = terminated or truncated
    return info


def _joint_ranges(env):
    ids = [env.model.joint(f"panda/{j}").id for j in ARM_JOINTS]
    return env.model.jnt_range[ids].T


def _franka_frames(q: np.ndarray) -> list[np.ndarray]:
    """Franka's link frames 1-7 at joint angles ``q`` (its documented modified Denavit-Hartenberg
    parameters: a, d, alpha per joint), in the base frame."""
    table = [(0, 0.333, 0), (0, 0, -np.pi / 2), (0, 0.316, np.pi / 2), (0.0825, 0, np.pi / 2)]
    table += [(-0.0825, 0.384, -np.pi / 2), (0, 0, np.pi / 2), (0.088, 0, np.pi / 2)]
    frames, T = [], np.eye(4)
    for (a, d, alpha), theta in zip(table, q, strict=True):
        ca, sa, ct, st = np.cos(alpha), np.sin(alpha), np.cos(theta), np.sin(theta)
        T = T @ np.array(
            [[ct, -st, 0, a], [st * ca, ct * ca, -sa, -d * sa], [st * sa, ct * sa, ca, d * ca], [0, 0, 0, 1]]
        )
        frames.append(T)
    return frames


def test_the_arms_links_are_frankas_with_its_identified_inertials_and_published_joint_limits():
    model = franka_spec().compile()
    data = mujoco.MjData(model)
    rng = np.random.default_rng(0)
    for _ in range(5):  # at any angles, the model's link frames are Franka's (its angles shifted at 6 and 7)
        franka_q = np.array([rng.uniform(lo, hi) for lo, hi in JOINT_LIMITS])
        data.qpos[:7] = franka_q - np.array(JOINT_ZERO_SHIFT)
        mujoco.mj_kinematics(model, data)
        for k, frame in enumerate(_franka_frames(franka_q), start=1):
            body = model.body(f"panda0_link{k}").id
            assert np.allclose(data.xpos[body], frame[:3, 3], atol=1e-4)
            assert np.allclose(data.xmat[body].reshape(3, 3), frame[:3, :3], atol=2e-3)  # the model's 1.57
    shifted = [(lo - s, hi - s) for (lo, hi), s in zip(JOINT_LIMITS, JOINT_ZERO_SHIFT, strict=True)]
    assert np.allclose(model.jnt_range[:7], shifted)
    # positive control of the frames: without the shift, link 7 is turned 45 degrees off Franka's
    data.qpos[:7] = 0.0
    mujoco.mj_kinematics(model, data)
    assert not np.allclose(
        data.xmat[model.body("panda0_link7").id].reshape(3, 3),
        _franka_frames(np.zeros(7))[6][:3, :3],
        atol=0.1,
    )
    for k in range(7):  # the identified inertials, not the meshes' uniform density (links 0-6)
        mass, com, _ = IDENTIFIED_INERTIALS[f"link{k}"]
        body = model.body(f"panda0_link{k}").id
        assert model.body_mass[body] == pytest.approx(mass) and np.allclose(model.body_ipos[body], com)
    link7 = model.body("panda0_link7").id  # link 7 carries the hand: Franka's two masses, its centre between
    assert model.body_mass[link7] == pytest.approx(
        IDENTIFIED_INERTIALS["link7"][0] + IDENTIFIED_INERTIALS["hand"][0]
    )
    assert IDENTIFIED_INERTIALS["link7"][1][2] < model.body_ipos[link7][2] < 0.107 + 0.03
    assert model.body_mass.sum() == pytest.approx(
        0.629769 + 4.970684 + 0.646926 + 3.228604 + 3.587895 + 1.225946 + 1.666555 + 0.735522 + 0.73 + 0.03
    )


def test_every_operation_starts_where_the_floating_gripper_does_inside_the_joint_limits():
    for task, op in OPERATIONS:
        floating, arm = AssemblyEnv(task, operation=op), AssemblyEnv(task, operation=op, robot="panda")
        floating.reset(seed=0)
        arm.reset(seed=0)
        tcp, flange = arm.gripper.flange_pose(arm.data), floating.gripper.flange_pose(floating.data)
        np.testing.assert_allclose(tcp.t, flange.t, atol=1e-9, err_msg=f"{task} {op}")
        np.testing.assert_allclose(tcp.R, np.eye(3), atol=1e-6)
        lo, hi = _joint_ranges(arm)
        q = arm.data.qpos[arm.gripper._qadr]
        assert np.all(q > lo + 0.1) and np.all(q < hi - 0.1), (task, op)
        # the base stands on the table or a pedestal, never below the table top, and the arm touches nothing
        assert arm.data.xpos[arm.gripper._base][2] >= TABLE_TOP - 1e-4, (task, op)
        assert _arm_contacts(arm) == [], (task, op, arm.gripper.mount)
        floating.close()
        arm.close()


def _arm_contacts(env) -> list[tuple[str, str]]:
    m, d = env.model, env.data
    mujoco.mj_forward(m, d)
    arm = set(env.gripper._colliding.tolist())
    return [
        (m.body(m.geom_bodyid[a]).name, m.body(m.geom_bodyid[b]).name)
        for a, b in d.contact.geom[: d.ncon]
        if a in arm or b in arm
    ]


def test_the_arms_links_collide_with_the_fixed_component_so_the_mount_has_to_clear_it():
    # chair op 17 (a screw into the side frame): from the usual side and height the forearm stands in the
    # frame; the mount chosen is another, and the arm there touches nothing
    env = AssemblyEnv("chair", operation=17, robot="panda")
    env.reset(seed=0)
    assert env.gripper.mount != (NOMINAL_GRASP[2], APPROACHES[0]) and _arm_contacts(env) == []
    spindle_at = env.data.xpos[env.gripper._spindle].copy()
    env.gripper._stand(env.data, spindle_at, NOMINAL_GRASP[2], nominal_posture()[0], APPROACHES[0], 0.0)
    hits = _arm_contacts(env)  # positive control: the links' collisions are live
    assert any(b == "side_frame_right" or a == "side_frame_right" for a, b in hits), hits
    assert env.gripper.flange_pose(env.data).R == pytest.approx(
        np.eye(3), abs=1e-6
    )  # any side: world-aligned


@pytest.mark.parametrize(
    "task,op", [("chair", 5), ("shoe_shelf", 1), ("shoe_shelf", 3), ("plane", 9), ("lego_figure", 7)]
)
def test_the_oracle_solves_with_the_arm_and_joints_and_torques_stay_in_their_limits(task, op):
    env = AssemblyEnv(task, operation=op, robot="panda")
    for seed in range(2):
        obs, info = env.reset(seed=seed)
        oracle = Oracle()
        oracle.reset(obs, info)
        lo, hi = _joint_ranges(env)
        done = False
        while not done:
            obs, _, terminated, truncated, info = env.step(oracle.act(obs, info))
            done = terminated or truncated
            q = env.data.qpos[env.gripper._qadr]
            assert np.all(q >= lo) and np.all(q <= hi)
            tau = np.abs(env.data.qfrc_actuator[env.gripper._dadr])
            assert np.all(tau <= np.array(TORQUE_LIMITS) + 1e-6)
        assert info["is_success"] and not info["sim_unstable"], (task, op, seed, info["translation_error"])


def test_a_screw_turns_through_the_spindle_while_the_arm_holds_its_wrist():
    env = AssemblyEnv("shoe_shelf", operation=1, robot="panda")
    info = _run(env, Oracle(), 0)
    assert info["is_success"]
    spun = abs(env.data.qpos[env.gripper._spindle_q])
    assert spun > 4 * np.pi  # more than two turns: beyond what the Panda's last joint could turn
    wrist = env.data.qpos[env.gripper._qadr][6]
    lo, hi = _joint_ranges(env)
    assert lo[6] < wrist < hi[6]


def test_the_blind_push_fails_with_the_arm():
    env = AssemblyEnv("plane", operation=1, robot="panda")
    wins = [_run(env, BelievedTarget(), seed)["is_success"] for seed in range(4)]
    assert not any(wins)
    env = AssemblyEnv("plane", operation=1, robot="panda", perturbation=0.0)
    assert _run(env, BelievedTarget(), 0)["is_success"]  # positive control: without an offset it goes in


def test_the_push_is_bounded_against_a_jam():
    """Pushing down onto the fixed part for many steps: the axial force settles at the task-space limit
    (30 N, as the floating gripper's), not growing with the commanded travel."""
    env = AssemblyEnv("plane", operation=1, robot="panda", perturbation=0.003, sensor_noise=0.0)
    env.reset(seed=0)
    forces = []
    for _ in range(60):
        env.step(np.array([0, 0, -1, 0, 0, 0], dtype=np.float32))
        forces.append(abs(env.gripper.wrench(env.data)[2]))
    assert max(forces[-20:]) <= 30.0 + 2.0
    assert max(forces) > 10.0  # positive control: it did push against something


def test_nothing_of_the_offset_reaches_the_observation_before_contact():
    """The same actions in the air under two hidden offsets: identical observations (sensor noise off),
    until contact, after which they differ (positive control)."""
    traces = []
    for seed in (0, 1):
        env = AssemblyEnv("plane", operation=1, robot="panda", sensor_noise=0.0)
        obs, info = env.reset(seed=seed)
        seen = [obs]
        for _ in range(25):
            obs, *_ = env.step(np.array([0, 0, -0.5, 0, 0, 0], dtype=np.float32))
            seen.append(obs)
        traces.append((np.array(seen), info["hidden_offset"]))
    (a, offset_a), (b, offset_b) = traces
    assert np.linalg.norm(offset_a - offset_b) > 1e-3
    np.testing.assert_array_equal(a[:5], b[:5])  # 5 steps x 1 mm: still 1.5 cm in the air
    assert np.abs(a[-5:] - b[-5:]).max() > 1e-3  # touched: the wrench differs


def test_the_arm_keeps_the_observation_contract_adds_its_joints_and_its_ids_are_registered():
    from connector_envs.contract import OBS, OBSERVATION_STRUCTURE

    env = gym.make("Connector/Plane-Panda-v0", operation=1, sensor_noise=0.0)
    arm = env.unwrapped
    assert arm.robot == "panda"
    structure = arm.observation_structure
    assert list(structure)[: len(OBSERVATION_STRUCTURE)] == list(OBSERVATION_STRUCTURE)  # the contract first
    assert list(structure)[len(OBSERVATION_STRUCTURE) :] == ["joint_positions", "joint_velocities"]
    obs, _ = env.reset(seed=0)
    assert obs.shape == (23 + 14,) and env.observation_space.contains(obs)
    obs, *_ = env.step(np.array([1, 0, 0, 0, 0, 0], dtype=np.float32))
    np.testing.assert_allclose(obs[23:30], arm.data.qpos[arm.gripper._qadr], atol=1e-6)
    np.testing.assert_allclose(obs[30:37], arm.data.qvel[arm.gripper._dadr], atol=1e-5)
    assert obs[OBS.velocity][0] > 0.005  # the contract's fields mean what they mean: moving along +x
    floating = AssemblyEnv("plane", operation=1)
    assert floating.observation_space.shape == (23,)  # the default embodiment's contract is unchanged
    assert sorted(connector_envs.registry.PANDA_ENV_IDS.values()) == sorted(TASKS)
    with pytest.raises(ValueError, match="floating, panda"):
        AssemblyEnv("plane", operation=1, robot="ur5")


@pytest.mark.slow
@pytest.mark.parametrize("level", list(PROTOCOLS))
@pytest.mark.parametrize(("task", "op"), OPERATIONS)
def test_the_oracle_solves_every_operation_with_the_arm(task, op, level):
    """Issue #30's validity bar: the oracle succeeds on >= 95 % of five seeds on every one of the 53
    operations with the arm, at every level, with no simulator fault."""
    env = AssemblyEnv(task, operation=op, protocol=level, robot="panda")
    outcomes = [_run(env, Oracle(), seed) for seed in range(5)]
    assert not any(o["sim_unstable"] for o in outcomes), [o["sim_fault"] for o in outcomes]
    assert sum(o["is_success"] for o in outcomes) >= 5, [o["translation_error"] for o in outcomes]


def test_the_arms_exported_scene_opens_in_the_envs_state_anywhere_and_holds_it(tmp_path):
    import shutil

    from connector_envs.export import KEYFRAME, export_scene

    env = AssemblyEnv("chair", operation=17, robot="panda")  # a mount on another side and a pedestal
    env.reset(seed=3)
    for _ in range(3):  # the controller as a few control steps leave it
        env.step(np.zeros(6))
    export_scene(env, tmp_path / "a")
    shutil.move(tmp_path / "a", tmp_path / "elsewhere")  # self-contained: the arm's meshes came along
    model = mujoco.MjModel.from_xml_path(str(tmp_path / "elsewhere" / "scene.xml"))
    assert model.nmesh == env.model.nmesh and model.nbody == env.model.nbody
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key(KEYFRAME).id)
    mujoco.mj_forward(model, data)
    np.testing.assert_allclose(data.xpos, env.data.xpos, atol=2e-6)  # (the XML's 6 digits)
    np.testing.assert_array_equal(model.geom_contype, env.model.geom_contype)  # the links' contacts too
    for _ in range(200):  # the task-space servos as the env left them hold the arm and the screw
        mujoco.mj_step(model, data)
    np.testing.assert_allclose(data.xpos, env.data.xpos, atol=2e-4)
    # positive control: the exported task-space rows are live: a setpoint 3 mm further in x (within the
    # servo's 4 mm lag) moves the tool by about that much, along x
    mujoco.mj_resetDataKeyframe(model, data, model.key(KEYFRAME).id)
    data.ctrl[model.actuator("panda/task0").id] += 0.003
    spindle = model.body("panda/spindle").id
    for _ in range(500):
        mujoco.mj_step(model, data)
    moved = data.xpos[spindle] - env.data.xpos[spindle]
    assert 0.002 < moved[0] < 0.004 and np.abs(moved[1:]).max() < 0.001, moved


def test_the_leaderboard_runs_the_arm_as_a_protocol_of_its_own(tmp_path):
    """``--set robot=panda``: the embodiment is a protocol setting (hashed only when it is not the floating
    gripper, so every committed protocol keeps its hash): its records carry their own protocol and the
    floating gripper's records never mix with them."""
    from connector_envs.benchmark import run_leaderboard
    from connector_envs.benchmark.records import load_records
    from connector_envs.protocol import PAPER, PROTOCOLS

    arm = PAPER.with_settings(robot="panda")
    assert arm.sha != PAPER.sha and arm.name == "paper+robot=panda"
    assert PAPER.with_settings(robot="floating") is PAPER  # positive control: the default is the paper's
    assert {p.robot for p in PROTOCOLS.values()} == {"floating"}
    kw = {"tasks": ["plane"], "strategies": ["grid"], "trials": 1, "operations": [1], "progress": False}
    board = run_leaderboard(tmp_path / "arm", protocol=arm, isolate=False, seeds="public", **kw)
    (record,) = load_records(tmp_path / "arm" / "trials.jsonl")
    assert record.protocol_id == arm.sha and board["trials"] == 1


def _held(drift):
    assert drift.stable
    assert drift.translation < 0.2e-3, f"{drift.translation * 1e3:.3f} mm"
    assert drift.rotation < 0.01, f"{drift.rotation * 1e3:.2f} mrad"


@pytest.mark.parametrize(("task", "op"), [("chair", 0), ("chair", 17), ("lego_figure", 0)])
def test_connections_and_grasps_hold_with_the_arm(task, op):
    """The floating gripper's hold checks (tests/test_physics.py) with the arm: a connection the oracle
    fastened through the arm, and the grasp in the arm's hand, under the task's loads."""
    from connector_envs.benchmark.validity import connection_drift, grasp_drift

    fastened, drift = connection_drift(task, op, seed=0, seconds=0.5, robot="panda")
    assert fastened
    _held(drift)
    _held(grasp_drift(task, op, seed=0, seconds=0.5, robot="panda"))


@pytest.mark.slow
@pytest.mark.parametrize(("task", "op"), OPERATIONS)
def test_every_connection_and_grasp_holds_with_the_arm_for_2_s_per_load(task, op):
    from connector_envs.benchmark.validity import connection_drift, grasp_drift

    fastened, drift = connection_drift(task, op, seed=0, seconds=2.0, robot="panda")
    assert fastened
    _held(drift)
    _held(grasp_drift(task, op, seed=0, seconds=2.0, robot="panda"))


def test_a_policy_trained_on_the_contracts_fields_reads_the_arms_observation_through_the_contract_view():
    pytest.importorskip("torch")
    from connector_envs.contract import OBS_SIZE
    from connector_envs.strategies.learned import TrainedPolicy

    policy = TrainedPolicy("plane-op9", seed=0)
    assert policy.env_inputs == OBS_SIZE  # trained on the floating gripper's 23 fields
    arm, floating = AssemblyEnv("plane", operation=9, robot="panda"), AssemblyEnv("plane", operation=9)
    obs, info = arm.reset(seed=0)
    assert obs.shape[0] > OBS_SIZE
    np.testing.assert_array_equal(policy.view(obs), obs[:OBS_SIZE])  # the contract's fields, first on both
    assert list(arm.observation_structure)[: len(floating.observation_structure)] == list(
        floating.observation_structure
    )
    policy.reset(obs, info)
    for _ in range(5):
        action = policy.act(obs, info)
        assert action.shape == (6,) and np.all(np.isfinite(action))
        obs, _, _, _, info = arm.step(action)
    flat, _ = floating.reset(seed=0)
    assert policy.view(flat) is flat  # the floating gripper's observation is the contract: unchanged


def test_export_of_a_panda_id_from_the_command_line_writes_the_arms_scene(tmp_path, capsys):
    from connector_envs.cli import main

    assert main(["export", "Connector/Plane-Panda-v0", "--operation", "1", "--out", str(tmp_path)]) == 0
    model = mujoco.MjModel.from_xml_path(str(tmp_path / "scene.xml"))
    assert model.body("panda/panda0_link7").id > 0 and model.ntendon == 6
    # the same id elsewhere is refused, not read as the floating gripper's task (the robot is the protocol's)
    assert (
        main(
            [
                "leaderboard",
                "--tasks",
                "Connector/Plane-Panda-v0",
                "--trials",
                "1",
                "--out",
                str(tmp_path / "lb"),
            ]
        )
        == 2
    )
    assert "unknown task 'Connector/Plane-Panda-v0'" in capsys.readouterr().err
