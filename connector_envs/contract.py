"""The observation / action contract between the env and every controller (scripted, reference, learned).

The env writes observations and reads actions in this layout; strategies and RL read observations by
name (``obs[OBS.force]``), never by index. Like Gymnasium's MuJoCo envs, the layout is also available as
``env.observation_structure`` (name -> size, in order).

| slice | name | meaning |
|---|---|---|
| 0-2 | ``believed_error`` | believed held attachment minus its target (m, world), without the hidden offset |
| 3-5 | ``tool_rotation`` | gripper rotation since the operation started (rotation vector, rad) |
| 6-8 | ``force`` | force at the wrist (N, flange frame; z along the tool axis) |
| 9-11 | ``torque`` | torque at the wrist (N m, flange frame) |
| 12-17 | ``velocity`` | gripper joint velocities (m/s, rad/s) |
| 18-20 | ``operation_type`` | one-hot: mortise-tenon, dowel, screw |
| 21 | ``screw_progress`` | 0 to 1 |
| 22 | ``screw_engaged`` | 0 or 1 |
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: Connection types, in the order of the observation's one-hot.
OP_TYPES: tuple[str, ...] = ("mortise_tenon", "dowel", "screw")

#: Observation fields, in order: name -> (size, bound). Values are clipped to the bound (m, rad, N, N m,
#: m/s and rad/s, flags).
OBSERVATION_FIELDS: dict[str, tuple[int, float]] = {
    "believed_error": (3, 5.0),
    "tool_rotation": (3, float(np.pi)),
    "force": (3, 1000.0),
    "torque": (3, 1000.0),
    "velocity": (6, 50.0),
    "operation_type": (3, 1.0),
    "screw_progress": (1, 1.0),
    "screw_engaged": (1, 1.0),
}


@dataclass(frozen=True)
class ObservationLayout:
    """Named slices of the observation vector (scalars are ``int`` indices)."""

    believed_error: slice
    tool_rotation: slice
    force: slice
    torque: slice
    wrench: slice  # force and torque together
    velocity: slice
    operation_type: slice
    screw_progress: int
    screw_engaged: int
    size: int


def _layout() -> ObservationLayout:
    starts: dict[str, slice | int] = {}
    i = 0
    for name, (size, _) in OBSERVATION_FIELDS.items():
        starts[name] = i if size == 1 else slice(i, i + size)
        i += size
    force, torque = starts["force"], starts["torque"]
    assert isinstance(force, slice) and isinstance(torque, slice)
    return ObservationLayout(**starts, wrench=slice(force.start, torque.stop), size=i)  # type: ignore[arg-type]


#: The observation layout: ``obs[OBS.believed_error]``, ``obs[OBS.screw_engaged]``, ...
OBS = _layout()
OBS_SIZE = OBS.size
#: Standard deviation of the sensor noise per observation field at ``sensor_noise=1`` (flags are exact).
#: Wrench: the signal noise of a Robotiq FT 300-S wrist sensor as its maker publishes it (0.1 N, 0.005 N m;
#: check the current datasheet before quoting); proprioception: a UR-class arm's encoders (10 um of flange
#: position, 0.1 mrad, 1 mm/s and 0.01 rad/s).
SENSOR_NOISE: dict[str, tuple[float, ...]] = {
    "believed_error": (10e-6,),
    "tool_rotation": (1e-4,),
    "force": (0.1,),
    "torque": (0.005,),
    "velocity": (1e-3, 1e-3, 1e-3, 0.01, 0.01, 0.01),
}
#: The fields an arm adds after the contract's (``robot="panda"``): its joints' angles (rad) and rates
#: (rad/s), read by name from ``env.observation_structure``; its encoders' noise (0.1 mrad, 1 mrad/s).
ARM_OBSERVATION_FIELDS: dict[str, tuple[int, float]] = {
    "joint_positions": (7, float(np.pi)),
    "joint_velocities": (7, 10.0),
}
ARM_SENSOR_NOISE: dict[str, tuple[float, ...]] = {"joint_positions": (1e-4,), "joint_velocities": (1e-3,)}


def observation_fields(arm: bool = False) -> dict[str, tuple[int, float]]:
    """The observation's fields in order (name -> (size, bound)): the contract's, and an arm's after them."""
    return {**OBSERVATION_FIELDS, **(ARM_OBSERVATION_FIELDS if arm else {})}


def observation_bound(arm: bool = False) -> np.ndarray:
    """Per-element bounds of the observation (:data:`OBS_BOUND`, an arm's fields after)."""
    fields = observation_fields(arm)
    return np.concatenate([np.full(size, bound, dtype=np.float32) for size, bound in fields.values()])


def observation_structure(arm: bool = False) -> dict[str, int]:
    """``env.observation_structure``: name -> size, in order (as Gymnasium's MuJoCo envs)."""
    return {name: size for name, (size, _) in observation_fields(arm).items()}


#: Per-element bounds of the contract's observation.
OBS_BOUND = observation_bound()
#: The contract's ``env.observation_structure``.
OBSERVATION_STRUCTURE = observation_structure()


def noise_std(scale: float = 1.0, arm: bool = False) -> np.ndarray:
    """Per-element standard deviation of the observation noise, :data:`SENSOR_NOISE` (and an arm's
    :data:`ARM_SENSOR_NOISE`) times ``scale``."""
    noise = {**SENSOR_NOISE, **ARM_SENSOR_NOISE}
    parts = []
    for name, (size, _) in observation_fields(arm).items():
        std = np.broadcast_to(np.asarray(noise.get(name, (0.0,)), dtype=float), (size,))
        parts.append(scale * std)
    return np.concatenate(parts)


#: Per-step action limits: translation (m), roll / pitch (rad), yaw (rad; yaw < 0 tightens a screw).
MAX_TRANSLATION = 0.002
MAX_TILT = 0.02
MAX_YAW = 0.3
#: The robot's controller, which a strategy may know: the servo's translational stiffness at the flange
#: (N/m: how far its target must lead to push with a force) and how far its target may lead the flange (m).
#: The floating gripper and the arm are built with them (tests/test_strategies.py ties the simulated gains).
SERVO_STIFFNESS = 4000.0
SERVO_LAG = 0.004
#: Action components, in order; each is in [-1, 1] and scaled by :data:`ACTION_SCALE`.
ACTION_NAMES: tuple[str, ...] = ("x", "y", "z", "roll", "pitch", "yaw")
ACTION_SIZE = len(ACTION_NAMES)
ACTION_SCALE = np.array([MAX_TRANSLATION] * 3 + [MAX_TILT, MAX_TILT, MAX_YAW])

#: What a strategy may know besides the observation: which operation it is doing, the operation's step
#: budget, what the manual's catalogue says of the held attachment (the screw's pitch, the diameter or
#: width and the insertion depth, m) and how well the believed pose is known (the bound of the hidden
#: perturbation per axis, m; not the perturbation itself). Everything else in ``info`` is ground truth.
PUBLIC_INFO: tuple[str, ...] = (
    "operation",
    "operation_type",
    "operation_stage",
    "screw_pitch",
    "step_budget",
    "attachment_diameter",
    "insertion_depth",
    "perturbation",
)


def public(info: dict | None) -> dict:
    """The public part of an env's ``info`` (:data:`PUBLIC_INFO`)."""
    return {k: info[k] for k in PUBLIC_INFO if k in info} if info else {}


def screw_engaged(obs: np.ndarray) -> bool:
    """The observation says the held screw's thread has caught."""
    return bool(obs[OBS.screw_engaged] > 0.5)
