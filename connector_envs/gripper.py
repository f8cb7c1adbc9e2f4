"""A floating gripper: six actuated joints (x, y, z slides, then roll, pitch, yaw hinges) ending in a
flange that holds the held component through a grasp weld, with a 6-axis force/torque sensor.

Position servos with force limits give the *bounded* push a real impedance-controlled arm has; their
targets are clamped close to the joints' actual positions, so a jammed insertion does not wind up a huge
push. Yaw is about the flange's z axis (the tool axis), which is world-vertical at the start of every
operation, so turning yaw turns a screw about its axis. Anything that offers the same small interface
(:meth:`bind`, :meth:`place`, :meth:`command`, :meth:`flange_pose`, :meth:`wrench`, :meth:`velocity`)
can replace it, e.g. an arm-mounted variant.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from .contract import SERVO_LAG, SERVO_STIFFNESS
from .geometry import Pose, clamp

JOINTS = ("x", "y", "z", "roll", "pitch", "yaw")


@dataclass(frozen=True)
class GripperConfig:
    """Servo gains and limits (SI units). ``lag`` bounds how far a target may lead its joint."""

    kp_translation: float = SERVO_STIFFNESS  # N/m (the contract's: strategies rely on it)
    kp_rotation: float = 300.0  # N m / rad: a stiff wrist, so a first contact does not tilt the part
    damping_ratio: float = 1.0
    force_limit: float = 30.0  # N per translation axis
    torque_limit: float = 5.0  # N m per rotation axis
    lag_translation: float = SERVO_LAG  # m
    lag_tilt: float = 0.08  # rad, roll and pitch
    lag_yaw: float = 0.5  # rad: more than one step's yaw, so screws turn at the commanded rate
    link_mass: float = 0.05  # kg, each link of the chain (gravity compensated)
    link_inertia: float = 1e-3  # kg m^2
    #: Joint armature (kg, kg m^2): without it a weld between a 1-2 kg panel and the 0.05 kg links chatters
    #: (10-20 mrad of grasp drift under 20 N at the grasp point); with it the grasp holds to ~0.01 mrad.
    armature_translation: float = 0.5
    armature_rotation: float = 0.005
    tilt_range: float = 0.6  # rad, roll and pitch


def add_wrench_sensors(spec: mujoco.MjSpec, prefix: str, site: str) -> None:
    """The force and torque sensors ``<prefix>/force`` and ``<prefix>/torque`` at ``site``: the 6-axis
    wrist sensor of either embodiment (the force the site's body takes from its parent, in the site's frame)."""
    for kind, sensor in (
        ("force", mujoco.mjtSensor.mjSENS_FORCE),
        ("torque", mujoco.mjtSensor.mjSENS_TORQUE),
    ):
        spec.add_sensor(name=f"{prefix}/{kind}", type=sensor, objtype=mujoco.mjtObj.mjOBJ_SITE, objname=site)


class FloatingGripper:
    """Builds the gripper into a spec and drives it in a compiled model."""

    prefix = "gripper"

    def __init__(
        self, config: GripperConfig | None = None, held_mass: float = 1.0, visual_scale: float = 1.0
    ):
        self.config = config or GripperConfig()
        self.held_mass = held_mass  # for the servo damping: the heaviest thing it carries
        self.visual_scale = visual_scale  # fingers drawn to the size of the parts
        self.tip = np.zeros(3)  # the flange point (the held attachment) in the flange body's frame
        self._ids: dict[str, np.ndarray] | None = None

    # ---- model building ----------------------------------------------------------------------------
    def build(self, spec: mujoco.MjSpec) -> mujoco.MjsBody:
        """Add the gripper to ``spec``; returns the flange body (the body grasp welds attach to)."""
        c = self.config
        parent = spec.worldbody
        axes = [(1, 0, 0), (0, 1, 0), (0, 0, 1)] * 2
        for i, name in enumerate(JOINTS):
            body = parent.add_body(name=f"{self.prefix}/{name}_link")
            body.gravcomp = 1.0
            body.mass = c.link_mass
            body.inertia = [c.link_inertia] * 3
            body.explicitinertial = True
            kind = mujoco.mjtJoint.mjJNT_SLIDE if i < 3 else mujoco.mjtJoint.mjJNT_HINGE
            joint = body.add_joint(name=f"{self.prefix}/{name}", type=kind, axis=list(axes[i]))
            if name in ("roll", "pitch"):
                joint.limited = True
                joint.range = [-c.tilt_range, c.tilt_range]
            rot = i >= 3
            kp = c.kp_rotation if rot else c.kp_translation
            armature = c.armature_rotation if rot else c.armature_translation
            joint.armature = armature
            inertia = armature + (
                (c.link_inertia + self.held_mass * 0.1**2) if rot else self.held_mass + 6 * c.link_mass
            )
            kv = 2.0 * c.damping_ratio * np.sqrt(kp * inertia)
            act = spec.add_actuator(
                name=f"{self.prefix}/{name}",
                trntype=mujoco.mjtTrn.mjTRN_JOINT,
                target=f"{self.prefix}/{name}",
            )
            act.set_to_position(kp=kp, kv=kv)
            act.forcelimited = True
            limit = c.torque_limit if rot else c.force_limit
            act.forcerange = [-limit, limit]
            parent = body
        flange = parent  # the yaw link is the flange
        flange.add_site(name=f"{self.prefix}/ft", size=[0.004, 0, 0], rgba=(0.2, 0.2, 0.2, 1), group=5)
        # the wrist camera (obs_mode's "wrist"): aimed per operation by ObservationCameras.aim
        flange.add_camera(name=self.wrist_camera, pos=[0.0, -0.05, 0.03], fovy=60.0)
        visual, k = spec.find_default("visual"), self.visual_scale
        for dx in (-1, 1):
            flange.add_geom(
                default=visual,
                type=mujoco.mjtGeom.mjGEOM_BOX,
                pos=[dx * 0.012 * k, 0, 0.03 * k],
                size=[0.003 * k, 0.008 * k, 0.02 * k],
                rgba=(0.22, 0.22, 0.26, 1.0),
            )
        flange.add_geom(
            default=visual,
            type=mujoco.mjtGeom.mjGEOM_CYLINDER,
            pos=[0, 0, 0.06 * k],
            size=[0.015 * k, 0.01 * k, 0],
            rgba=(0.22, 0.22, 0.26, 1.0),
        )
        add_wrench_sensors(spec, self.prefix, f"{self.prefix}/ft")
        return flange

    @property
    def wrist_camera(self) -> str:
        return f"{self.prefix}/wrist"

    @property
    def flange_name(self) -> str:
        return f"{self.prefix}/yaw_link"

    # ---- runtime -------------------------------------------------------------------------------------
    def bind(self, model: mujoco.MjModel) -> None:
        """Look every id up once."""
        joints = [model.joint(f"{self.prefix}/{n}") for n in JOINTS]
        self._qadr = np.array([j.qposadr[0] for j in joints])
        self._dadr = np.array([j.dofadr[0] for j in joints])
        self._act = np.array([model.actuator(f"{self.prefix}/{n}").id for n in JOINTS])
        self._flange = model.body(self.flange_name).id
        self._force = model.sensor(f"{self.prefix}/force").adr[0]
        self._torque = model.sensor(f"{self.prefix}/torque").adr[0]
        c = self.config
        self._lag = np.array([c.lag_translation] * 3 + [c.lag_tilt] * 2 + [c.lag_yaw])

    def place(self, data: mujoco.MjData, position: np.ndarray, yaw: float = 0.0, reach: float = 0.0) -> None:
        """Put the flange at ``position`` with the tool axis vertical; targets follow. (``reach``, how far
        the held component reaches up from the held point, matters to an arm's hand, not here.)"""
        q = np.concatenate([position, [0.0, 0.0, yaw]])
        data.qpos[self._qadr] = q
        data.qvel[self._dadr] = 0.0
        data.ctrl[self._act] = q

    def shift(self, data: mujoco.MjData, delta: np.ndarray, axes: tuple[int, ...] = (0, 1, 2)) -> None:
        """Move the gripper (joints and targets) by ``delta`` along the given world axes, at once."""
        for a in axes:
            data.qpos[self._qadr[a]] += delta[a]
            data.ctrl[self._act[a]] += delta[a]

    def command(self, data: mujoco.MjData, delta: np.ndarray) -> None:
        """Move the joint targets by ``delta`` (x, y, z in m; roll, pitch, yaw in rad), keeping each
        target within its lag of the joint's actual position (bounded push, no wind-up)."""
        q = data.qpos[self._qadr]
        target = data.ctrl[self._act] + delta
        data.ctrl[self._act] = clamp(target, q - self._lag, q + self._lag)

    def flange_pose(self, data: mujoco.MjData) -> Pose:
        return Pose(data.xmat[self._flange].reshape(3, 3).copy(), data.xpos[self._flange].copy())

    def wrench(self, data: mujoco.MjData) -> np.ndarray:
        """Force (N) and torque (N m) the flange feels, in the flange frame."""
        return np.concatenate(
            [data.sensordata[self._force : self._force + 3], data.sensordata[self._torque : self._torque + 3]]
        )

    def velocity(self, data: mujoco.MjData) -> np.ndarray:
        """Joint velocities: linear (m/s, world axes) then roll, pitch, yaw rates (rad/s)."""
        return data.qvel[self._dadr].copy()

    def joint_state(self, data: mujoco.MjData) -> np.ndarray:
        """What an arm adds to the observation: nothing here (the contract's fields say it all)."""
        return np.zeros(0)
