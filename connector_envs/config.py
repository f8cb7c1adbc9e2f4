"""The arguments of :class:`~connector_envs.env.AssemblyEnv`, checked once, in one frozen dataclass."""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass

from .registry import INSERTION_BUDGET, SCREW_BUDGET

#: Success of an operation (Section V-C): held component within these of its ground-truth pose.
SUCCESS_ROTATION = 0.05  # rad
SUCCESS_TRANSLATION = 0.2e-3  # m

#: Default weight of the dense distance reward: -1 per cm of distance to the target, per step.
DISTANCE_WEIGHT = 100.0
#: Render modes, as Gymnasium's MuJoCo envs name them (``depth_array``: metres from the camera).
RENDER_MODES = ("human", "rgb_array", "depth_array")
#: How a single-operation episode holds its fixed component: as static bodies, or as free bodies on soft
#: fixture welds (what the full task does, where the fixed component changes from one operation to the next).
FIXTURES = ("static", "weld")
#: The embodiments: the floating gripper (the default, and the committed leaderboards') and the Franka
#: Panda arm (``connector_envs.arm``; the ``arm`` extra).
ROBOTS = ("floating", "panda")
#: Sliding friction coefficient of the parts' and connectors' collision geometry (wood on wood, dry: the top
#: of the 0.25-0.5 range), unless a protocol draws it per episode (``friction_min`` < ``friction_max``).
SLIDING_FRICTION = 0.5
#: Float arguments that must be >= 0, and those that must be > 0.
NON_NEGATIVE = (
    "perturbation",
    "rotation_perturbation",
    "rotation_reach",
    "start_height",
    "distance_weight",
    "time_penalty",
    "sensor_noise",
    "force_bias",
    "torque_bias",
    "force_drift",
    "friction_min",
    "friction_max",
)
POSITIVE = ("timestep", "control_frequency", "success_rotation", "success_translation")
#: Upper bounds (SI units): beyond them nothing is simulated that the benchmark means (a 1e300 offset
#: overflows the reward to -inf before any fault check can see it).
MAXIMA = {
    "perturbation": 0.05,
    "rotation_perturbation": math.pi,
    "rotation_reach": 0.05,
    "start_height": 0.5,
    "distance_weight": 1e6,
    "time_penalty": 1e3,
    "sensor_noise": 100.0,
    "force_bias": 100.0,
    "torque_bias": 10.0,
    "force_drift": 10.0,
    "friction_min": 2.0,
    "friction_max": 2.0,
    "latency": 50,
    "timestep": 0.01,
    "control_frequency": 1000.0,
    "success_rotation": math.pi,
    "success_translation": 0.05,
    "insertion_budget": 1_000_000,
    "screw_budget": 1_000_000,
}


@dataclass(frozen=True)
class EnvConfig:
    """Everything but the task that shapes an episode (see the env's docstring for their meaning).

    Raises:
        ValueError: on a value out of range; the message names the argument and what it must be.
    """

    operation: int | None = None
    perturbation: float = 0.003
    rotation_perturbation: float = 0.0
    rotation_reach: float = 0.0
    start_height: float = 0.02
    timestep: float = 0.002
    control_frequency: float = 20.0
    insertion_budget: int = INSERTION_BUDGET
    screw_budget: int = SCREW_BUDGET
    success_rotation: float = SUCCESS_ROTATION
    success_translation: float = SUCCESS_TRANSLATION
    distance_weight: float = DISTANCE_WEIGHT
    time_penalty: float = 0.0
    sensor_noise: float = 1.0
    force_bias: float = 0.0
    torque_bias: float = 0.0
    force_drift: float = 0.0
    latency: int = 0
    friction_min: float = SLIDING_FRICTION
    friction_max: float = SLIDING_FRICTION
    render_mode: str | None = None
    width: int = 480
    height: int = 360
    fixture: str = "static"
    robot: str = "floating"
    camera_name: str | None = None
    camera_id: int | None = None

    def __post_init__(self) -> None:
        for name in NON_NEGATIVE + POSITIVE:
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, numbers.Real):
                raise ValueError(f"{name} must be a number, got {value!r}")
            low = value < 0 or (name in POSITIVE and value == 0)
            if not math.isfinite(value) or low or value > MAXIMA[name]:
                bound = ">= 0" if name in NON_NEGATIVE else "> 0"
                raise ValueError(
                    f"{name} must be a finite number {bound} and <= {MAXIMA[name]:g}, got {value!r}"
                )
            object.__setattr__(self, name, float(value))
        if self.friction_min > self.friction_max:
            raise ValueError(
                f"friction_min must be <= friction_max, got {self.friction_min!r} > {self.friction_max!r}"
            )
        if self.frame_skip < 1 or abs(self.frame_skip * self.timestep * self.control_frequency - 1.0) > 1e-6:
            raise ValueError(
                f"1 / control_frequency must be a whole number of timesteps; got {self.control_frequency} Hz "
                f"at {self.timestep} s"
            )
        for name in ("insertion_budget", "screw_budget"):
            value = getattr(self, name)
            # numpy integers count, booleans do not
            if (
                isinstance(value, bool)
                or not isinstance(value, numbers.Integral)
                or not 0 < value <= MAXIMA[name]
            ):
                raise ValueError(f"{name} must be a positive int <= {MAXIMA[name]}, got {value!r}")
            object.__setattr__(self, name, int(value))
        if isinstance(self.latency, bool) or not isinstance(self.latency, numbers.Integral):
            raise ValueError(f"latency must be a whole number of control steps, got {self.latency!r}")
        if not 0 <= self.latency <= MAXIMA["latency"]:
            raise ValueError(f"latency must be in 0..{MAXIMA['latency']} control steps, got {self.latency!r}")
        object.__setattr__(self, "latency", int(self.latency))
        if self.fixture not in FIXTURES:
            raise ValueError(f"fixture must be one of {list(FIXTURES)}, got {self.fixture!r}")
        if self.robot not in ROBOTS:
            raise ValueError(f"robot must be one of {', '.join(ROBOTS)}; got {self.robot!r}")
        if self.render_mode is not None and self.render_mode not in RENDER_MODES:
            raise ValueError(
                f"render_mode must be one of {list(RENDER_MODES)} or None, got {self.render_mode!r}"
            )
        if self.camera_name is not None and self.camera_id is not None:
            raise ValueError("give camera_name or camera_id, not both")
        for name in ("width", "height"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, numbers.Integral) or not 0 < value <= 8192:
                raise ValueError(f"{name} must be a whole number of pixels in 1..8192, got {value!r}")

    @property
    def frame_skip(self) -> int:
        """Physics steps per control step."""
        return round(1.0 / (self.control_frequency * self.timestep))

    def check_operation(self, n_operations: int) -> None:
        """``operation`` must be None (the full task) or the index of one of the task's operations."""
        op = self.operation
        if op is not None and (isinstance(op, bool) or not isinstance(op, int) or not 0 <= op < n_operations):
            raise ValueError(
                f"operation must be None (full task) or an int in [0, {n_operations - 1}], got {op!r}"
            )
