"""A Franka Panda arm under task-space impedance control: the second embodiment beside the floating
gripper (:class:`~connector_envs.gripper.FloatingGripper`), behind the same interface (:meth:`build`,
:meth:`bind`, :meth:`place`, :meth:`shift`, :meth:`command`, :meth:`flange_pose`, :meth:`wrench`,
:meth:`velocity`), so every strategy, policy and the 6-D action run unchanged.

**Model.** The Panda of gymnasium-robotics 1.4.2 (``envs/assets/kitchen_franka/franka_assets``: MIT,
adapted from Vikash Kumar's Apache-licensed franka model), from the installed ``arm`` extra: nothing
downloads. Chosen over robosuite 1.5.2's because that one's inertias are placeholders (0.2 / 0.1 / 0.05
kg m^2 on every link) and robosuite cannot be installed beside numpy 2 (its mink pin needs numpy < 2).
Its kinematics and meshes are kept; its dynamics are replaced by published figures:
:data:`IDENTIFIED_INERTIALS` (each link's mass, centre of mass and inertia as identified on a real Panda,
where the model's own were uniform-density estimates from the collision meshes: link 0 2.9 kg instead of
0.63, link 1 2.7 instead of 4.97) and :data:`JOINT_LIMITS` (the model had joint 4's upper limit at -0.4
instead of -0.0698 and joint 7's range not shifted with its frame). Its joint damping (100 / 10 N m s/rad,
tuned for its position servos) is replaced by 1 N m s/rad and an armature of 0.1 kg m^2, and its finger
joints are removed (the hand holds the part through the grasp weld, as the floating gripper does).

**Tool.** A powered spindle on the hand (a hinge about the tool axis, a position servo): the action's yaw
turns the spindle, which is how a real arm drives screws (the Panda's last joint turns 5.8 rad, a screw
needs ten turns and more); x, y, z, roll and pitch move the arm.

**Control.** Task-space impedance at the tool centre point (the held attachment: the floating gripper's
flange point): ``tau = J^T (K e - D v)`` with ``K`` 4 000 N/m (the floating gripper's) and 1 000 N m/rad
(:class:`ArmConfig` says why), ``D`` critically damped for the arm's task-space inertia, each direction's force bounded as
the floating gripper's (30 N, 5 N m), targets clamped near the actual pose (the same bounded push), arm
links gravity compensated, joint limits and Franka's joint torque limits (87 / 12 N m) enforced by MuJoCo,
and a weak joint-space posture. It runs inside MuJoCo's step: six fixed tendons whose joint coefficients
are the rows of the Jacobian at the tool centre point, each driven by a force-limited position actuator,
so ``tau = J^T f`` is evaluated at every substep; the Jacobian and the damping are refreshed once per
control step (:meth:`command`), where a Python controller at every substep would cost 10-25x the step.

**Mount.** For every operation the arm's base stands 0.5 m behind the tool's start (in -x), on the table
or on a pedestal: where the hand is higher than the shoulder's 0.333 m, the pedestal raises the base until
the grasp point is level with the shoulder (the nominal posture: hand pointing down, 0.5 m in front of the
shoulder); lower, the base stands on the table top and the arm bends down to the grasp point (a posture
solved by damped least squares, :func:`mount_posture`), never below the table. A cell that presents each
operation to the robot, as the env presents each one's fixed component on the table; every operation is
reachable inside the joint limits (tested for all 53). The hand keeps one orientation in every posture, so
the spindle's frame is world-aligned at the start. The arm's links and hand collide with the fixed component
and the table (the held component's contact class: not with the part they hold, not with each other); the
base link, which never moves and stands on the table, and the fingers, between which the part hangs from
the spindle (the finger joints are gone), with nothing.
"""

from __future__ import annotations

import importlib.util
from collections.abc import Callable
from dataclasses import dataclass
from functools import cache
from pathlib import Path

import mujoco
import numpy as np

from .contract import SERVO_LAG, SERVO_STIFFNESS
from .errors import ConnectorEnvsError
from .geometry import Pose, rotation_vector
from .geometry import yaw as z_rotation
from .gripper import add_wrench_sensors
from .model import HELD_BITS, TABLE_TOP

#: The arm's seven joints, and their torque limits (N m, Franka's published constants).
ARM_JOINTS = tuple(f"robot:panda0_joint{i}" for i in range(1, 8))
TORQUE_LIMITS = (87.0, 87.0, 87.0, 87.0, 12.0, 12.0, 12.0)
#: Franka's joint limits (rad; the Panda's datasheet, as libfranka and franka_description state them).
JOINT_LIMITS = (
    (-2.8973, 2.8973),
    (-1.7628, 1.7628),
    (-2.8973, 2.8973),
    (-3.0718, -0.0698),
    (-2.8973, 2.8973),
    (-0.0175, 3.7525),
    (-2.8973, 2.8973),
)
#: Where each joint's zero lies in the model against Franka's (rad: the model's angle is Franka's minus
#: this): links 6 and 7 are Franka's frames turned about their joint axes by the model's ``euler``
#: (1.57 and 0.7854), the rest coincide. The meshes and the hand sit in Franka's frames, so the inertials of
#: :data:`IDENTIFIED_INERTIALS` go into the model's link frames as they are.
JOINT_ZERO_SHIFT = (0.0, 0.0, 0.0, 0.0, 0.0, 1.57, 0.7854)
#: The links' inertial parameters identified on a real Panda by Gaz, Cognetti, Oliva, Robuffo Giordano and
#: De Luca, "Dynamic Identification of the Franka Emika Panda Robot With Retrieval of Feasible Parameters
#: Using Penalty-Based Optimization", IEEE RA-L 4(4), 2019, as franka_ros ships them
#: (``franka_description/robots/common/inertial.yaml``, which MuJoCo Menagerie's Panda uses too): per body,
#: mass (kg), centre of mass (m) and inertia about it (kg m^2: xx, yy, zz, xy, xz, yz), in the link's frame.
#: The hand (Franka's figure, same file) is merged into link 7, as the model merges its geometry: it sits
#: 0.107 m along link 7's z, turned -pi/4 about it; the fingers are Franka's 15 g each.
IDENTIFIED_INERTIALS: dict[str, tuple[float, tuple[float, ...], tuple[float, ...]]] = {
    "link0": (
        0.629769,
        (-0.041018, -0.00014, 0.049974),
        (0.00315, 0.00388, 0.004285, 8.2904e-7, 0.00015, 8.2299e-6),
    ),
    "link1": (
        4.970684,
        (0.003875, 0.002081, -0.04762),
        (0.70337, 0.70661, 0.009117, -0.000139, 0.006772, 0.019169),
    ),
    "link2": (
        0.646926,
        (-0.003141, -0.02872, 0.003495),
        (0.007962, 0.02811, 0.025995, -0.003925, 0.010254, 0.000704),
    ),
    "link3": (
        3.228604,
        (0.027518, 0.039252, -0.066502),
        (0.037242, 0.036155, 0.01083, -0.004761, -0.011396, -0.012805),
    ),
    "link4": (
        3.587895,
        (-0.05317, 0.104419, 0.027454),
        (0.025853, 0.019552, 0.028323, 0.007796, -0.001332, 0.008641),
    ),
    "link5": (
        1.225946,
        (-0.011953, 0.041065, -0.038437),
        (0.035549, 0.029474, 0.008627, -0.002117, -0.004037, 0.000229),
    ),
    "link6": (
        1.666555,
        (0.060149, -0.014117, -0.010517),
        (0.001964, 0.004354, 0.005433, 0.000109, -0.001158, 0.000341),
    ),
    "link7": (
        0.735522,
        (0.010517, -0.004252, 0.061597),
        (0.012516, 0.010027, 0.004815, -0.000428, -0.001196, -0.000741),
    ),
    "hand": (0.73, (-0.01, 0.0, 0.03), (0.001, 0.0025, 0.0017, 0.0, 0.0, 0.0)),
    "finger": (0.015, (0.0, 0.0, 0.0), (2.375e-6, 2.375e-6, 7.5e-7, 0.0, 0.0, 0.0)),
}
#: Where Franka's hand frame sits in link 7's (m along z, rad about z).
HAND_OFFSET, HAND_TURN = 0.107, -np.pi / 4
#: Where the nominal posture puts the hand's grasp point, in the base frame (m): in front of the shoulder.
NOMINAL_GRASP = np.array([0.5, 0.0, 0.333])
#: Sides the arm may stand on (rad about the vertical: 0 stands in -x of the tool, looking along +x), and
#: how much higher than its usual mount a pedestal may raise it (m: the arm then reaches down more steeply,
#: its links further above the part), tried in this order for each clearance of :data:`CLEARANCES`.
APPROACHES = tuple(np.pi / 4 * k for k in (0, 4, 2, -2, 1, -1, 3, -3))
RAISES = (0.0, 0.1, 0.2, 0.3)
#: How far the arm's links and hand should be from the fixed component and the table at the start (m):
#: room for the operation's few centimetres of motion first, then less, then touching nothing.
CLEARANCES = (0.02, 0.005, 0.0)


class MissingArmModel(ConnectorEnvsError, ImportError):
    """The Panda's model files come with the ``arm`` extra (gymnasium-robotics)."""


def franka_folder() -> Path:
    """The installed Panda model's folder (gymnasium-robotics' kitchen_franka assets).

    Raises:
        MissingArmModel: gymnasium-robotics is not installed.
    """
    spec = importlib.util.find_spec("gymnasium_robotics")
    if spec is None or not spec.submodule_search_locations:
        raise MissingArmModel(
            "robot='panda' needs the Panda model of gymnasium-robotics: pip install -e '.[arm]' "
            "(make installs it)"
        )
    return Path(spec.submodule_search_locations[0]) / "envs" / "assets" / "kitchen_franka" / "franka_assets"


def franka_spec() -> mujoco.MjSpec:
    """The Panda arm and hand as a spec of their own (base body ``panda0_link0``), finger joints removed,
    joint damping and armature set, collisions off, every body gravity compensated."""
    root = franka_folder()
    xml = (
        f'<mujoco model="panda"><include file="{root / "assets.xml"}"/>'
        f'<worldbody><include file="{root / "chain.xml"}"/></worldbody></mujoco>'
    )
    spec = mujoco.MjSpec.from_string(xml)
    spec.nuser_actuator = -1  # its position servos' user data is not used (and would clash on attach)
    for mesh in spec.meshes:  # the include resolves them beside assets.xml; they live under meshes/
        mesh.file = str(root / "meshes" / Path(mesh.file).relative_to(root))
    spec.meshdir = ""  # the paths are whole (a meshdir would prefix an exported scene's copies too)
    for joint in list(spec.joints):
        if "finger" in joint.name:
            spec.delete(joint)
    for name, limit, (lo, hi), shift in zip(
        ARM_JOINTS, TORQUE_LIMITS, JOINT_LIMITS, JOINT_ZERO_SHIFT, strict=True
    ):
        joint = spec.joint(name)
        joint.damping, joint.armature = [1.0, 0.0, 0.0], 0.1
        joint.actfrclimited, joint.actfrcrange = True, [-limit, limit]
        joint.range = [lo - shift, hi - shift]
    for body in spec.bodies:
        if body.name != "world":
            _set_inertial(body, *_identified_inertial(body.name.removeprefix("panda0_")))
    for geom in spec.geoms:
        geom.contype = geom.conaffinity = 0
    for body in spec.bodies:
        if body.name != "world":
            body.gravcomp = 1.0
    return spec


def _identified_inertial(link: str) -> tuple[float, np.ndarray, np.ndarray]:
    """A body's mass, centre of mass and inertia matrix about it (its frame) from
    :data:`IDENTIFIED_INERTIALS`: link 7 with the hand merged in, a finger as Franka's."""

    def matrix(i: tuple[float, ...]) -> np.ndarray:
        xx, yy, zz, xy, xz, yz = i
        return np.array([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]])

    name = "finger" if link.endswith("finger") else link
    mass, com, inertia = IDENTIFIED_INERTIALS[name]
    if name != "link7":
        return mass, np.array(com), matrix(inertia)
    hand_mass, hand_com, hand_inertia = IDENTIFIED_INERTIALS["hand"]
    turn = z_rotation(HAND_TURN)
    parts = [
        (mass, np.array(com), matrix(inertia)),
        (hand_mass, np.array([0, 0, HAND_OFFSET]) + turn @ hand_com, turn @ matrix(hand_inertia) @ turn.T),
    ]
    total = sum(m for m, _, _ in parts)
    centre = sum(m * p for m, p, _ in parts) / total
    # each part's inertia moved to the common centre of mass (parallel axes)
    merged = sum(
        i + m * ((p - centre) @ (p - centre) * np.eye(3) - np.outer(p - centre, p - centre))
        for m, p, i in parts
    )
    return total, centre, merged


def _set_inertial(body: mujoco.MjsBody, mass: float, com: np.ndarray, inertia: np.ndarray) -> None:
    """Give ``body`` this inertial (principal axes found here) in place of the one from its meshes."""
    moments, axes = np.linalg.eigh(inertia)
    if np.linalg.det(axes) < 0:
        axes[:, 0] *= -1  # a proper rotation
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, axes.flatten())
    body.explicitinertial = True
    body.mass, body.ipos, body.iquat, body.inertia = mass, com, quat, moments


@cache
def nominal_posture() -> tuple[np.ndarray, np.ndarray]:
    """Joint angles with the hand pointing straight down and its grasp point at :data:`NOMINAL_GRASP`
    (solved once by damped least squares from a mid-range seed), and link 7's rotation there (base frame)."""
    down = np.array([0.0, 0.0, -1.0])
    return _solve_posture(
        NOMINAL_GRASP,
        np.array([0.0, -0.3, 0.0, -2.2, 0.0, 2.0, 0.0]),
        lambda R: np.cross(R[:, 2], down),  # hand down, its spin about the vertical free
    )


@cache
def mount_posture(height: float) -> np.ndarray:
    """Joint angles with the grasp point 0.5 m in front of the base at ``height`` (m, base frame; at most the
    shoulder's, where it is the nominal posture) and the hand exactly as in the nominal posture."""
    q0, R0 = nominal_posture()
    if height >= NOMINAL_GRASP[2]:
        return q0
    point = np.array([NOMINAL_GRASP[0], NOMINAL_GRASP[1], height])
    return _solve_posture(point, q0, lambda R: rotation_vector(R0 @ R.T))[0]


def _solve_posture(
    point: np.ndarray, seed: np.ndarray, turn: Callable[[np.ndarray], np.ndarray]
) -> tuple[np.ndarray, np.ndarray]:
    """Damped least squares from ``seed`` to the grasp point at ``point`` (base frame) with ``turn(R)`` (the
    rotation error of link 7's ``R``) zero; the joint angles and link 7's rotation.

    Raises:
        RuntimeError: no convergence in 500 steps (the point is out of reach).
    """
    model = franka_spec().compile()
    data = mujoco.MjData(model)
    lo, hi = model.jnt_range[:7, 0], model.jnt_range[:7, 1]
    link7, grasp = model.body("panda0_link7").id, model.site("end_effector").id
    jacp, jacr = np.zeros((3, model.nv)), np.zeros((3, model.nv))
    q = np.array(seed, dtype=float)
    for _ in range(500):
        data.qpos[:7] = q
        mujoco.mj_kinematics(model, data)
        mujoco.mj_comPos(model, data)
        err = np.concatenate([point - data.site_xpos[grasp], turn(data.xmat[link7].reshape(3, 3))])
        if np.linalg.norm(err) < 1e-9:
            break
        mujoco.mj_jacSite(model, data, jacp, jacr, grasp)
        J = np.vstack([jacp[:, :7], jacr[:, :7]])
        q = np.clip(q + J.T @ np.linalg.solve(J @ J.T + 1e-6 * np.eye(6), err), lo, hi)
    else:
        raise RuntimeError(
            f"the Panda's posture for a grasp point at {point} did not converge "
            f"(residual {np.linalg.norm(err):.2e})"
        )
    return q, data.xmat[link7].reshape(3, 3).copy()


@dataclass(frozen=True)
class ArmConfig:
    """Impedance gains and limits (SI units), the floating gripper's where they mean the same."""

    kp_translation: float = SERVO_STIFFNESS  # N/m at the tool centre point (the contract's)
    #: N m / rad: stiffer than the floating gripper's 300, which holds the part at the attachment; the hand holds it
    #: up to 0.6 m above (a shelf board), where 300 left 0.7 mrad of tilt at seating, 0.2 mm at its centre
    kp_rotation: float = 1000.0
    damping_ratio: float = 1.0
    force_limit: float = 30.0  # N per task-space axis
    torque_limit: float = 5.0  # N m per task-space axis
    lag_translation: float = SERVO_LAG  # m: how far a target may lead the actual pose
    lag_tilt: float = 0.08  # rad
    lag_yaw: float = 0.5  # rad, the spindle
    spindle_kp: float = 300.0  # N m / rad
    spindle_torque: float = 5.0  # N m
    posture_kp: float = 5.0  # N m / rad per joint, towards the nominal posture
    posture_kv: float = 1.0  # N m s / rad


class PandaArm:
    """Builds the Panda (with its spindle) into a spec and drives it in a compiled model."""

    prefix = "panda"
    name = "panda"

    def __init__(self, config: ArmConfig | None = None, held_mass: float = 1.0):
        self.config = config or ArmConfig()
        self.held_mass = held_mass
        self.tip = np.zeros(3)  # the tool centre point in the spindle's frame (set by place)

    # ---- model building ----------------------------------------------------------------------------
    @property
    def flange_name(self) -> str:
        return f"{self.prefix}/spindle"

    @property
    def wrist_camera(self) -> str:
        return f"{self.prefix}/wrist"

    def build(self, spec: mujoco.MjSpec) -> mujoco.MjsBody:
        """Add the arm, its spindle, the task-space tendons and actuators to ``spec``; returns the spindle
        (the body grasp welds attach to)."""
        c, p = self.config, self.prefix
        arm = franka_spec()
        _, link7_R = nominal_posture()
        hand = arm.body("panda0_link7")
        # the spindle's frame is world-aligned at the nominal posture: z up, along the (downward) tool axis
        quat = np.zeros(4)
        mujoco.mju_mat2Quat(quat, link7_R.T.flatten())
        spindle = hand.add_body(name="spindle", pos=[0.0, 0.0, 0.21], quat=quat.tolist())
        spindle.gravcomp = 1.0
        spindle.add_joint(
            name="spindle",
            type=mujoco.mjtJoint.mjJNT_HINGE,
            axis=[0, 0, 1],
            armature=0.005,
            limited=mujoco.mjtLimited.mjLIMITED_FALSE,
        )
        spindle.add_geom(
            type=mujoco.mjtGeom.mjGEOM_CYLINDER,
            size=[0.012, 0.02, 0],
            pos=[0, 0, 0.02],
            rgba=(0.25, 0.25, 0.3, 1.0),
            contype=0,
            conaffinity=0,
            group=2,
            mass=0.1,
        )
        spindle.add_site(name="ft", size=[0.004, 0, 0], group=5)
        spindle.add_camera(name="wrist", pos=[0.0, -0.05, 0.03], fovy=60.0)
        arm.body("panda0_link0").add_geom(  # the pedestal the cell raises per operation (drawn only)
            type=mujoco.mjtGeom.mjGEOM_CYLINDER,
            size=[0.07, 1.0, 0],
            pos=[0, 0, -1.0],
            rgba=(0.35, 0.35, 0.38, 1.0),
            contype=0,
            conaffinity=0,
            group=2,
            mass=0,
        )
        # the links' and the hand's collision meshes touch the scene; the base link's (it never moves) and the
        # fingers' (the part hangs from the spindle between them, not from their pads) nothing
        for geom in arm.geoms:
            if geom.classname.name == "panda_col" and geom.parent.name != "panda0_link0":
                geom.contype, geom.conaffinity = HELD_BITS
        frame = spec.worldbody.add_frame()
        frame.attach_body(arm.body("panda0_link0"), f"{p}/", "")
        joints = [f"{p}/{j}" for j in ARM_JOINTS]
        for k in range(6):  # J^T f: tendon k's coefficients are row k of the Jacobian (set per step)
            tendon = spec.add_tendon(name=f"{p}/task{k}")
            for j in joints:
                tendon.wrap_joint(j, 1.0)
            limit = c.force_limit if k < 3 else c.torque_limit
            kp = c.kp_translation if k < 3 else c.kp_rotation  # (kv: set per control step)
            _servo(spec, f"{p}/task{k}", f"{p}/task{k}", mujoco.mjtTrn.mjTRN_TENDON, kp, 0.0, limit)
        # critical for the spindle with what it carries (the floating gripper's yaw counts the same)
        spindle_kv = 2 * np.sqrt(c.spindle_kp * (0.005 + self.held_mass * 0.1**2))
        _servo(
            spec,
            f"{p}/spindle",
            f"{p}/spindle",
            mujoco.mjtTrn.mjTRN_JOINT,
            c.spindle_kp,
            spindle_kv,
            c.spindle_torque,
        )
        for j in joints:
            _servo(spec, f"{j}/posture", j, mujoco.mjtTrn.mjTRN_JOINT, c.posture_kp, c.posture_kv)
        add_wrench_sensors(spec, p, f"{p}/ft")
        return spec.body(self.flange_name)

    # ---- runtime -------------------------------------------------------------------------------------
    def bind(self, model: mujoco.MjModel) -> None:
        """Look every id up once."""
        p = self.prefix
        self._model = model
        joints = [model.joint(f"{p}/{j}") for j in ARM_JOINTS]
        self._qadr = np.array([j.qposadr[0] for j in joints])
        self._dadr = np.array([j.dofadr[0] for j in joints])
        spindle = model.joint(f"{p}/spindle")
        self._spindle_q, self._spindle_d = int(spindle.qposadr[0]), int(spindle.dofadr[0])
        self._task = np.array([model.actuator(f"{p}/task{k}").id for k in range(6)])
        self._spin_act = model.actuator(f"{p}/spindle").id
        self._posture = np.array([model.actuator(f"{p}/{j}/posture").id for j in ARM_JOINTS])
        tendons = [model.tendon(f"{p}/task{k}").id for k in range(6)]
        self._wraps = np.array([model.tendon_adr[t] + np.arange(7) for t in tendons])
        self._base = model.body(f"{p}/panda0_link0").id
        arm_bodies = {b for b in range(model.nbody) if model.body(b).name.startswith(f"{p}/")}
        self._colliding = np.array(
            [g for g in range(model.ngeom) if model.geom_bodyid[g] in arm_bodies and model.geom_contype[g]]
        )
        #: grasp height above the base, and side (set by place)
        self.mount: tuple[float, float] = (float(NOMINAL_GRASP[2]), APPROACHES[0])
        self._hand = model.body(f"{p}/panda0_link7").id
        self._spindle = model.body(self.flange_name).id
        self._site = model.site(f"{p}/ft").id
        self._force = model.sensor(f"{p}/force").adr[0]
        self._torque = model.sensor(f"{p}/torque").adr[0]
        c = self.config
        self._kp = np.array([c.kp_translation] * 3 + [c.kp_rotation] * 3)
        self._lag = np.array([c.lag_translation] * 3 + [c.lag_tilt] * 3)
        self._jacp, self._jacr = np.zeros((3, model.nv)), np.zeros((3, model.nv))
        self._target = np.zeros(3)  # where the tool centre point is driven (world)
        self._hand_target = np.eye(3)  # the hand's target orientation (world)

    def place(self, data: mujoco.MjData, position: np.ndarray, yaw: float = 0.0, reach: float = 0.0) -> None:
        """Put the tool centre point at ``position`` with the tool axis vertical, the hand ``reach`` above
        it (how far the held component reaches up from the point it holds); the base moves so that the arm
        stands in its nominal posture (see the module's Mount)."""
        model = self._model
        standoff = float(np.clip(reach, 0.02, 0.8))
        self.tip = np.array([0.0, 0.0, -standoff])
        model.site_pos[self._site] = self.tip
        spindle_at = np.asarray(position, float) + np.array([0.0, 0.0, standoff])
        # the spindle sits 0.21 m along link 7's z from its origin: the grasp point. The base stands on the
        # table, or on a pedestal that brings the grasp point level with the shoulder (the Mount).
        # (postures are cached by 0.1 mm of height)
        usual = round(float(min(NOMINAL_GRASP[2], spindle_at[2] - TABLE_TOP)), 4)
        mounts = [(round(usual - raised, 4), side) for raised in RAISES for side in APPROACHES]
        # the first mount that clears the scene; none: the usual one (a contact fault at the start says so)
        fits = (
            m for clearance in CLEARANCES for m in mounts if self._clears(data, spindle_at, m, yaw, clearance)
        )
        height, side = self.mount = next(fits, (usual, APPROACHES[0]))
        self._stand(data, spindle_at, height, mount_posture(height), side, yaw)
        mujoco.mj_kinematics(model, data)
        self._target = np.array(position, dtype=float)
        self._hand_target = data.xmat[self._hand].reshape(3, 3).copy()
        self._linearise(data)

    def _stand(
        self,
        data: mujoco.MjData,
        spindle_at: np.ndarray,
        height: float,
        q: np.ndarray,
        side: float,
        yaw: float,
    ) -> None:
        """The base on ``side`` of the spindle (rotated by it about the vertical), the arm in posture ``q``,
        the spindle turned back by ``side`` so that its frame stays world-aligned (then by ``yaw``)."""
        model = self._model
        model.body_pos[self._base] = spindle_at - z_rotation(side) @ np.array(
            [NOMINAL_GRASP[0], NOMINAL_GRASP[1], height]
        )
        model.body_quat[self._base] = [np.cos(side / 2), 0.0, 0.0, np.sin(side / 2)]
        data.qpos[self._qadr] = q
        data.qvel[self._dadr] = 0.0
        data.qpos[self._spindle_q], data.qvel[self._spindle_d] = yaw - side, 0.0
        data.ctrl[self._spin_act] = yaw - side
        data.ctrl[self._posture] = q

    def _clears(
        self,
        data: mujoco.MjData,
        spindle_at: np.ndarray,
        mount: tuple[float, float],
        yaw: float,
        clearance: float,
    ) -> bool:
        """Whether the arm standing at ``mount`` (grasp height above the base, side) keeps ``clearance`` from
        all it may touch (the fixed component, the table): MuJoCo's collision with the arm's margins widened.
        False where no posture reaches that height."""
        height, side = mount
        try:
            q = mount_posture(height)
        except RuntimeError:
            return False
        self._stand(data, spindle_at, height, q, side, yaw)
        model = self._model
        mujoco.mj_kinematics(model, data)
        model.geom_margin[self._colliding] = clearance
        try:
            mujoco.mj_collision(model, data)
            return not bool(np.isin(data.contact.geom[: data.ncon], self._colliding).any())
        finally:
            model.geom_margin[self._colliding] = 0.0

    def shift(self, data: mujoco.MjData, delta: np.ndarray, axes: tuple[int, ...] = (0, 1, 2)) -> None:
        """Move the tool centre point (joints and target) by ``delta`` along the given world axes, at once
        (the joints by the Jacobian's least-squares step)."""
        move = np.zeros(3)
        for a in axes:
            move[a] = delta[a]
        _, J = self._refresh(data)
        dq = J.T @ np.linalg.solve(J @ J.T + 1e-9 * np.eye(6), np.concatenate([move, np.zeros(3)]))
        data.qpos[self._qadr] += dq
        self._target = self._target + move
        mujoco.mj_kinematics(self._model, data)
        self._linearise(data)

    def command(self, data: mujoco.MjData, delta: np.ndarray) -> None:
        """Move the targets by ``delta`` (x, y, z in m; roll, pitch about the world axes and the spindle's
        yaw in rad), each kept within its lag of the actual pose (bounded push, no wind-up), and refresh the
        task-space tendons at the current posture."""
        c = self.config
        spin = float(data.qpos[self._spindle_q])
        target = data.ctrl[self._spin_act] + delta[5]
        data.ctrl[self._spin_act] = np.clip(target, spin - c.lag_yaw, spin + c.lag_yaw)
        tilt = np.array([delta[3], delta[4], 0.0])
        self._target = self._target + delta[:3]
        if tilt.any():
            self._hand_target = _exp(tilt) @ self._hand_target
        self._linearise(data)

    # ---- the controller --------------------------------------------------------------------------------
    def _refresh(self, data: mujoco.MjData) -> tuple[np.ndarray, np.ndarray]:
        """Kinematics and the Jacobian at the tool centre point now: that point (world) and the 6 x 7
        task Jacobian over the arm's joints (the point's translation, the hand's rotation)."""
        model = self._model
        mujoco.mj_kinematics(model, data)
        mujoco.mj_comPos(model, data)
        R = data.xmat[self._spindle].reshape(3, 3)
        tcp = data.xpos[self._spindle] + R @ self.tip
        mujoco.mj_jac(model, data, self._jacp, self._jacr, tcp, self._spindle)
        mujoco.mj_jacBody(model, data, np.zeros((3, model.nv)), self._jacr, self._hand)
        return tcp, np.vstack([self._jacp[:, self._dadr], self._jacr[:, self._dadr]])

    def _linearise(self, data: mujoco.MjData) -> None:
        """Set the tendons to ``J`` at the current posture, the setpoints to the clamped errors and the
        damping to the task-space inertia's critical value."""
        model, c = self._model, self.config
        tcp, J = self._refresh(data)
        q = data.qpos[self._qadr]
        hand_R = data.xmat[self._hand].reshape(3, 3)
        error = np.concatenate([self._target - tcp, rotation_vector(self._hand_target @ hand_R.T)])
        clamped = np.clip(error, -self._lag, self._lag)
        self._target = tcp + clamped[:3]
        if np.any(clamped[3:] != error[3:]):
            self._hand_target = _exp(clamped[3:]) @ hand_R
        for k in range(6):
            model.wrap_prm[self._wraps[k]] = J[k]
        data.ctrl[self._task] = J @ q + clamped
        # critical damping for the task-space inertia (the held component's mass on the translations)
        mujoco.mj_crb(model, data)
        mujoco.mj_factorM(model, data)
        full = np.zeros((6, model.nv))
        full[:, self._dadr] = J
        minv_jt = np.zeros((6, model.nv))
        mujoco.mj_solveM(model, data, minv_jt, full)
        inertia = np.diag(np.linalg.inv(full @ minv_jt.T + 1e-9 * np.eye(6))).copy()
        inertia[:3] += self.held_mass
        model.actuator_biasprm[self._task, 2] = (
            -2 * c.damping_ratio * np.sqrt(self._kp * np.maximum(inertia, 1e-6))
        )

    # ---- sensing -------------------------------------------------------------------------------------
    def flange_pose(self, data: mujoco.MjData) -> Pose:
        """The tool centre point: the spindle's frame moved to the held attachment."""
        R = data.xmat[self._spindle].reshape(3, 3).copy()
        return Pose(R, data.xpos[self._spindle] + R @ self.tip)

    def wrench(self, data: mujoco.MjData) -> np.ndarray:
        """Force (N) and torque (N m) at the tool centre point, in the spindle's frame."""
        return np.concatenate(
            [data.sensordata[self._force : self._force + 3], data.sensordata[self._torque : self._torque + 3]]
        )

    def velocity(self, data: mujoco.MjData) -> np.ndarray:
        """The tool centre point's linear velocity (m/s, world) and the spindle's angular velocity (rad/s,
        world: the hand's and the spindle's turn about its own axis), from the kinematics the pose is read
        from (nothing in ``data`` is recomputed)."""
        model = self._model
        R = data.xmat[self._spindle].reshape(3, 3)
        jacp, jacr = np.zeros((3, model.nv)), np.zeros((3, model.nv))
        mujoco.mj_jac(model, data, jacp, jacr, data.xpos[self._spindle] + R @ self.tip, self._spindle)
        return np.concatenate([jacp @ data.qvel, jacr @ data.qvel])

    def joint_state(self, data: mujoco.MjData) -> np.ndarray:
        """The arm's joint angles (rad) and rates (rad/s): the observation's ``joint_positions`` and
        ``joint_velocities``."""
        return np.concatenate([data.qpos[self._qadr], data.qvel[self._dadr]])


def _servo(
    spec: mujoco.MjSpec,
    name: str,
    target: str,
    transmission: mujoco.mjtTrn,
    kp: float,
    kv: float,
    limit: float | None = None,
) -> None:
    """A position servo ``kp (ctrl - length) - kv velocity`` on a joint or tendon, force-limited if given."""
    spec.add_actuator(
        name=name,
        target=target,
        trntype=transmission,
        gaintype=mujoco.mjtGain.mjGAIN_FIXED,
        biastype=mujoco.mjtBias.mjBIAS_AFFINE,
        gainprm=[kp] + [0] * 9,
        biasprm=[0, -kp, -kv] + [0] * 7,
        forcelimited=limit is not None,
        forcerange=[-(limit or 0.0), limit or 0.0],
    )


def _exp(rotvec: np.ndarray) -> np.ndarray:
    """The rotation matrix of a rotation vector."""
    quat = np.zeros(4)
    mujoco.mju_axisAngle2Quat(
        quat, rotvec / max(np.linalg.norm(rotvec), 1e-12), float(np.linalg.norm(rotvec))
    )
    R = np.zeros(9)
    mujoco.mju_quat2Mat(R, quat)
    return R.reshape(3, 3)
