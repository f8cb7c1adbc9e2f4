"""One Gymnasium environment class for every task, driven by its assembly graph.

The env is a facade: the arguments are an :class:`~connector_envs.config.EnvConfig`, the operations'
plans come from :mod:`connector_envs.planning`, the connection state machines from
:mod:`connector_envs.mechanics`, the reward from :mod:`connector_envs.rewards` and the observation layout
from :mod:`connector_envs.contract`.
"""

from __future__ import annotations

import collections
import os
import sys
from collections.abc import Sequence
from dataclasses import replace
from typing import Any, ClassVar, NamedTuple

import gymnasium as gym
import mujoco
import numpy as np
from gymnasium import spaces

from .arm import PandaArm
from .cameras import CAMERAS, SCENE_CAMERA, ImageSettings, ObservationCameras
from .config import DISTANCE_WEIGHT, RENDER_MODES, SLIDING_FRICTION, EnvConfig
from .contract import (
    ACTION_SCALE,
    ACTION_SIZE,
    OBS,
    OP_TYPES,
    noise_std,
    observation_bound,
    observation_structure,
)
from .errors import ConnectorEnvsError
from .faults import detect_fault
from .geometry import Pose, clamp, length, quat, rotation_vector, yaw
from .graph import Operation
from .gripper import FloatingGripper, GripperConfig
from .mechanics import STATE_NAMES, ConnectionMechanics, State
from .model import (
    FIXED_BITS,
    HELD_BITS,
    LIP_BIT,
    PARKED_BITS,
    PARKING,
    TABLE_BITS,
    build_model,
    set_multiple_contact_points,
)
from .planning import OperationPlan, bounding_points, design_poses, plan_operation
from .protocol import Protocol, get_protocol
from .registry import task_name
from .rewards import reward_terms, zero_terms
from .task import Task, load_task
from .welds import body_pose, pose_error, release, set_weld, welded_groups


class Outcome(NamedTuple):
    """The state of an operation against its ground truth (see :meth:`AssemblyEnv.outcome`)."""

    operation_type: str
    fastened: bool
    rotation_error: float
    translation_error: float
    success: bool
    sim_fault: str = ""  # why the simulation was found unphysical; "" when it was not


class Evaluation(NamedTuple):
    """The current operation judged against its ground truth, once per step: what the reward, the
    termination, the info and :meth:`AssemblyEnv.outcome` all read."""

    rotation_error: float  # of the held component (rad)
    translation_error: float  # of the held component (m)
    fastened: bool  # every connection of the operation fastened
    success: bool  # fastened within the success thresholds, and the simulation sound


class GroundTruth(NamedTuple):
    """What the env knows and a strategy must not (see :meth:`AssemblyEnv.ground_truth`): for runners,
    tests and privileged training, never for a strategy under evaluation."""

    operation: int
    held_body: str  # the body the gripper holds
    reference_body: str  # the fixed body the held component's ground truth is relative to
    hidden_offset: np.ndarray  # the fixed component's offset from its believed pose (m)
    attachment_distance: float  # true distance of the held attachment to its target (m)
    rotation_error: float  # of the held component (rad)
    translation_error: float  # of the held component (m)
    connections: dict[str, State]  # of the current operation


#: How many times a start in contact draws its hidden spin again (:meth:`AssemblyEnv._perturb_legally`).
SPIN_DRAWS = 100


class AssemblyEnv(gym.Env):
    """Connector-aware assembly of one task, operation by operation.

    ## Description
    The parts, dowels and screws of a task (``chair``, ``shoe_shelf``, ``plane``, ``lego_figure`` or a
    bring-your-own task folder) are free MuJoCo bodies. Each connection operation of the task's graph
    (``AssemblyGraph.operations()``) fixes one component on the table — rotated so that the insertion axis
    is vertical — and puts the held component (a part, a sub-assembly or a connector) in a floating
    gripper above its aligned pose. Mortise-tenon joints and dowels weld when they are really seated;
    screws must be turned to be driven in (see :mod:`connector_envs.mechanics`).

    ## Action Space
    ``Box(-1, 1, (6,), float32)``: deltas of the gripper's target per step, scaled by 2 mm (x, y, z in
    world axes), 0.02 rad (roll, pitch) and 0.3 rad (yaw about the tool axis; negative yaw tightens a
    right-hand screw). Targets are clamped near the gripper's actual pose, so pushes stay bounded.

    ## Observation Space
    ``Box(-bound, bound, (23,), float32)`` (values clipped to ``OBS_BOUND``), laid out by
    :mod:`connector_envs.contract` (read it by name: ``obs[OBS.force]``; ``env.observation_structure``
    maps names to sizes):

    | index | name | meaning |
    |---|---|---|
    | 0-2 | believed_error | believed held attachment minus its target (m, world), without the hidden offset |
    | 3-5 | tool_rotation | gripper rotation since the operation started (rotation vector, rad) |
    | 6-8 | force | force (N) at the wrist, flange frame |
    | 9-11 | torque | torque (N m) at the wrist, flange frame |
    | 12-17 | velocity | gripper joint velocities (m/s, rad/s) |
    | 18-20 | operation_type | one-hot: mortise-tenon, dowel, screw |
    | 21 | screw_progress | 0 to 1 |
    | 22 | screw_engaged | 0 or 1 |

    Every channel but the flags carries seeded sensor noise (``sensor_noise``). A protocol may add what a
    real wrist sensor and its link add (off in the paper's): a constant bias of the episode on the force and
    torque channels (uniform within ``force_bias`` N, ``torque_bias`` N m per axis), a force drift growing
    linearly with time (a rate within ``force_drift`` N/s per axis), and ``latency``: each observation is
    the one of that many control steps before (at the start, the first).

    ``obs_mode`` adds images (:mod:`connector_envs.cameras`): ``"rgb"`` / ``"rgbd"`` give a ``Dict`` of
    ``"<camera>_rgb"`` (``Box(0, 255, (image_height, image_width, 3), uint8)``) and, for rgbd,
    ``"<camera>_depth"`` (``Box(0, 5, (image_height, image_width, 1), float32)``, metres), for each of
    ``cameras``: ``"wrist"``, on the gripper beside the held attachment, and ``"scene"``, in front of the
    operation's believed target at a distance that grows with the task; ``"state+rgb"`` / ``"state+rgbd"``
    add the vector above as ``"state"``. Images show the hole where it really is, as a real camera would:
    an image observation is a different benchmark from the state one, whose protocol, leaderboard and
    validity checks are the state vector's. ``env.state_space`` is the vector's space in every mode.

    ## Rewards
    ``-distance_weight * dist - rot_err - time_penalty + 5 * d(screw progress) + 2 on fastening + 10 on
    success``, where ``dist`` is the true distance (m) of the held attachment to its target and ``rot_err``
    the held component's rotation error (rad). The defaults (``distance_weight`` 100 per m, i.e. -1 per cm,
    ``time_penalty`` 0) give a dense reward; ``distance_weight=0`` with a ``time_penalty`` gives one that
    only counts steps until success (the shipped screw policy was trained with it; docs/rl.md). The terms
    are in ``info["reward_terms"]``.

    ## Starting State
    The held component starts exactly in the gripper, ``start_height`` (2 cm; screws: their length + 2 cm,
    so the tip is 2 cm above the hole) above its aligned pose along world z. The fixed component sits off
    its believed pose by a hidden uniform offset of ``perturbation`` (3 mm) per axis (and a spin of up to
    ``rotation_perturbation`` about the vertical through the believed target, and no more than turns the
    component's farthest point by ``rotation_reach``): a perception or fixturing error no signal shows before
    contact. The observation's target is the believed one; ``info["hidden_offset"]`` and
    ``info["hidden_spin"]`` have the truth.

    ## Episode End
    Full-task mode (``operation=None``) walks through every operation; it terminates after the last one
    and truncates when an operation runs out of its step budget (400 steps, screws 600). Each operation has
    a hidden offset of its own, and the parts fastened before keep the poses they really reached (errors
    accumulate). On the step that ends an operation, the errors and ``is_success`` are the ended
    operation's, the operation's brief (``operation``, its type, stage, budget, ...) the next one's, to which
    the observation belongs. With
    ``operation=k`` the episode is that one operation (earlier ones already fastened) and terminates when
    its connections are fastened. An operation succeeds when all its connections are fastened and the held
    component is within 0.05 rad and 0.2 mm of its ground-truth pose (``info["is_success"]``). A simulation
    that goes unstable — a MuJoCo warning, a non-finite state, a body ejected faster than 5 m/s or a contact
    deeper than 1 mm (:mod:`connector_envs.faults`) — truncates with ``info["sim_unstable"] = True`` and
    the reason in ``info["sim_fault"]``; ``reset`` recovers.

    ## Arguments
    ``task``, ``operation``, ``protocol`` (a :class:`~connector_envs.protocol.Protocol` or a name of
    :data:`~connector_envs.protocol.PROTOCOLS`, default ``"paper"``: the settings below that change a
    trial's outcome; each of them given here changes the protocol's, ``None`` keeps it), ``perturbation``
    (m), ``rotation_perturbation`` (rad, about the vertical), ``rotation_reach`` (m: if not 0, the spin is
    also bounded so that it moves no point of the fixed component farther than this),
    ``start_height`` (m), ``timestep`` (s), ``control_frequency`` (Hz), ``insertion_budget``,
    ``screw_budget`` (steps), ``success_rotation`` (rad), ``success_translation`` (m), ``distance_weight``
    (reward per m of distance), ``time_penalty`` (reward per step), ``sensor_noise`` (scale of the seeded
    Gaussian noise on the wrench and proprioceptive observations, 1 = a Robotiq FT 300-S wrist sensor and
    a UR-class arm's encoders, :data:`~connector_envs.contract.SENSOR_NOISE`; 0 = exact, for debugging),
    ``render_mode`` (``"rgb_array"``, ``"depth_array"``: metres from the camera, or ``"human"``: MuJoCo's
    passive viewer, which needs a display; without one it raises and ``metadata["render_modes"]`` leaves
    it out), ``width``, ``height`` (pixels), ``camera_name`` / ``camera_id`` (a camera of the model:
    ``"track"``, the default, follows the gripper; ``camera_id=-1`` is MuJoCo's free camera),
    ``fixture`` (how a single-operation episode holds its fixed component: ``"static"``, bodies without
    joints, or ``"weld"``, free bodies on fixture welds as in the full task), ``force_bias`` (N),
    ``torque_bias`` (N m), ``force_drift`` (N/s) and ``latency`` (control steps): the sensor model above;
    ``friction_min``, ``friction_max``: each part's and connector's sliding friction, drawn per episode
    (default both 0.5: fixed);
    ``obs_mode`` (``"state"``, the default, ``"rgb"``, ``"rgbd"``, ``"state+rgb"``, ``"state+rgbd"``),
    ``cameras`` (of ``"wrist"``, ``"scene"``; default both), ``image_width``, ``image_height`` (pixels,
    default 64): the image observations above.

    ``gym.make`` wraps the env in a ``TimeLimit`` of its own step budget (``env.max_episode_steps``: the
    operation's with ``operation=k``, the sum of all of them for the full task), so
    ``env.spec.max_episode_steps`` is right for the episode made.

    ## Version History
    * v0: initial release; ``obs_mode`` images added without changing the state observation or the physics.
    """

    metadata: ClassVar[dict[str, Any]] = {"render_modes": list(RENDER_MODES), "render_fps": 20}

    def __init__(
        self,
        task: str | Task = "chair",
        operation: int | None = None,
        perturbation: float | None = None,
        rotation_perturbation: float | None = None,
        rotation_reach: float | None = None,
        start_height: float | None = None,
        timestep: float | None = None,
        control_frequency: float | None = None,
        insertion_budget: int | None = None,
        screw_budget: int | None = None,
        success_rotation: float | None = None,
        success_translation: float | None = None,
        distance_weight: float = DISTANCE_WEIGHT,
        time_penalty: float = 0.0,
        sensor_noise: float | None = None,
        render_mode: str | None = None,
        width: int = 480,
        height: int = 360,
        fixture: str | None = None,
        camera_name: str | None = None,
        camera_id: int | None = None,
        protocol: str | Protocol | None = None,
        force_bias: float | None = None,
        torque_bias: float | None = None,
        force_drift: float | None = None,
        latency: int | None = None,
        friction_min: float | None = None,
        friction_max: float | None = None,
        obs_mode: str = "state",
        cameras: str | Sequence[str] = CAMERAS,
        image_width: int = 64,
        image_height: int = 64,
        robot: str | None = None,
    ):
        if isinstance(task, str):
            task_name(task, env_ids=False)  # a shipped task or a task folder (UnknownTaskError lists them)
        if isinstance(operation, np.integer):
            operation = int(operation)
        self.task = load_task(task) if isinstance(task, str | os.PathLike) else task
        self._ops = self.task.graph.operations()
        given = {
            "perturbation": perturbation,
            "rotation_perturbation": rotation_perturbation,
            "rotation_reach": rotation_reach,
            "start_height": start_height,
            "timestep": timestep,
            "control_frequency": control_frequency,
            "insertion_budget": insertion_budget,
            "screw_budget": screw_budget,
            "success_rotation": success_rotation,
            "success_translation": success_translation,
            "sensor_noise": sensor_noise,
            "fixture": fixture,
            "force_bias": force_bias,
            "torque_bias": torque_bias,
            "force_drift": force_drift,
            "latency": latency,
            "friction_min": friction_min,
            "friction_max": friction_max,
            "robot": robot,
        }
        # the protocol's settings, with those given here changed (None: the protocol's)
        self._protocol = get_protocol(protocol).with_settings(
            **{k: v for k, v in given.items() if v is not None}
        )
        self.config = EnvConfig(
            operation=operation,
            distance_weight=distance_weight,
            time_penalty=time_penalty,
            render_mode=render_mode,
            width=width,
            height=height,
            camera_name=camera_name,
            camera_id=camera_id,
            **self._protocol.settings(),
        )
        self.config.check_operation(len(self._ops))
        self.images = ImageSettings(obs_mode, cameras, image_width, image_height)
        display = has_display()
        if self.config.render_mode == "human" and not display:
            raise NoDisplayError(
                "render_mode='human' opens MuJoCo's viewer window, and this machine has no display "
                "(neither DISPLAY nor WAYLAND_DISPLAY is set). Use render_mode='rgb_array' (with "
                "gymnasium.wrappers.RecordVideo for a video: the video extra), `connector-envs export` for a scene to open "
                "elsewhere, or run under a virtual display (xvfb-run)."
            )
        cfg = self.config
        self.operation = cfg.operation
        self.perturbation, self.rotation_perturbation = cfg.perturbation, cfg.rotation_perturbation
        self.frame_skip = cfg.frame_skip
        self.render_mode, self.width, self.height = cfg.render_mode, cfg.width, cfg.height
        # The modes this machine can render: "human" needs a display (Gymnasium's check_env tries each).
        modes = [m for m in RENDER_MODES if m != "human" or display]
        self.metadata = {**self.metadata, "render_modes": modes, "render_fps": round(cfg.control_frequency)}

        heaviest = max(p.inertial.mass for p in self.task.parts.values())
        extent = float(np.ptp(np.array([p.pose.t for p in self.task.parts.values()]), axis=0).max())
        self.robot = robot = cfg.robot
        scale = float(np.clip(extent / 0.4, 0.1, 1.0))
        self.gripper: FloatingGripper | PandaArm = (
            FloatingGripper(GripperConfig(), held_mass=heaviest, visual_scale=scale)
            if robot == "floating"
            else PandaArm(held_mass=heaviest)
        )
        # A single-operation episode simulates only what the operation touches, its fixed component static
        # unless asked otherwise (see build_model).
        scene: set[str] | None = None
        static: tuple[str, ...] = ()
        ops = self._ops
        if self.operation is not None:
            op = self._ops[self.operation]
            scene, static = {*op.fixed, *op.held}, (op.fixed if cfg.fixture == "static" else ())
            ops = [op]
        threads = tuple(o.instances[0] for o in ops if o.stage == "fastening")  # the screws fastened here
        self._scene = (scene, static, threads)  # what build_model was given (export rebuilds the same spec)
        self.model, self.index = build_model(self.task, self.gripper, cfg.timestep, scene, static, threads)
        self.data = mujoco.MjData(self.model)
        idx = self.index
        for body in idx.bodies.values():
            self.model.body_gravcomp[body] = 1.0  # the gripper carries, the fixture holds
        self.model.geom_contype[idx.table], self.model.geom_conaffinity[idx.table] = TABLE_BITS
        self._design = design_poses(self.task)
        # Plans of the operations in the scene; in a single-operation scene, an earlier operation that built a
        # component parked elsewhere has no plan (None).
        self._plans: list[OperationPlan | None] = [
            plan_operation(
                self.task, idx, self._design, op, cfg.start_height, cfg.insertion_budget, cfg.screw_budget
            )
            if all(b in idx.bodies for b in (*op.fixed, *op.held))
            else None
            for op in self._ops
        ]
        self._mechanics = ConnectionMechanics(self.model, self.data, idx, self.gripper, self._ops)
        self.action_space = spaces.Box(-1.0, 1.0, (ACTION_SIZE,), dtype=np.float32)
        arm = robot != "floating"  # an arm adds its joints' fields after the contract's
        self._bound = observation_bound(arm)
        self.state_space = spaces.Box(-self._bound, self._bound, dtype=np.float32)
        self.observation_space = self.images.space(self.state_space)
        # aimed at every operation whatever obs_mode (render_mode may use them); they render only for images
        self.camera = self._camera(cfg.camera_name, cfg.camera_id)
        wrist = self.model.camera(self.gripper.wrist_camera).id
        near = self.images.images or self.camera in {wrist, self.model.camera(SCENE_CAMERA).id}
        self._cameras = ObservationCameras(self.model, self.images, wrist, extent, near)
        self.observation_structure = observation_structure(arm)
        self._noise_std = noise_std(cfg.sensor_noise, arm)
        self._noise_rng = np.random.default_rng(0)
        self._bias, self._drift = np.zeros(self._bound.size), np.zeros(self._bound.size)  # per episode
        self._sensor_errors = bool(cfg.force_bias or cfg.torque_bias or cfg.force_drift)
        self._sensed: collections.deque[np.ndarray] = collections.deque(maxlen=cfg.latency + 1)
        self._elapsed = 0  # control steps since reset (the drift's clock)
        self._renderer: mujoco.Renderer | None = None
        self._viewer: Any = None
        # the episode's state: every attribute is made here, reset() and _begin() set it
        self._k = 0 if self.operation is None else self.operation
        self._reset_once = self._ended = False
        self._op_success: dict[int, bool] = {}  # operation index -> succeeded, once it ended
        self._unstable, self._fault = False, ""  # the simulation went unstable (and why)
        self._op_steps = 0  # control steps of the current operation
        self._believed_target = np.zeros(3)  # where the strategy believes the target is (world)
        self._offset = np.zeros(3)  # the hidden offset of the current operation's fixed component
        self._spin = 0.0  # and its hidden spin about the vertical (rad)
        self._flange_start = np.eye(3)  # the flange's rotation when the operation began

    # ---- episode -------------------------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        if options is not None and not isinstance(options, dict):
            raise TypeError(f"options must be a dict or None, got {type(options).__name__}")
        if options:  # nothing a reset could take: every setting is the protocol's, fixed per env
            raise ValueError(
                f"reset() takes no options, got {sorted(options)}: pass settings to the env "
                "(gym.make(id, perturbation=..., protocol=...)) or, for a curriculum, set_perturbation()"
            )
        super().reset(seed=seed)
        self._reset_once, self._ended = True, False
        mujoco.mj_resetData(self.model, self.data)
        self.data.eq_active[self.index.all_welds] = 0
        self._mechanics.reset()
        self._op_success = {}
        self._unstable, self._fault = False, ""
        self._k = 0 if self.operation is None else self.operation
        for op, plan in zip(self._ops[: self._k], self._plans, strict=False):
            # single-operation episodes: earlier ones fastened as designed
            self._mechanics.fasten_as_designed(op, plan, self._design)
            self._op_success[op.index] = True
        self._begin(self._k, fresh=True)
        # a start that is already unphysical (MuJoCo reset itself while settling, a part placed deep inside
        # another, a non-finite state) is a simulator fault of this episode, truncated at its first step
        self._fault = detect_fault(self.model, self.data, self.index, 0)
        sensor_seed = int(self.np_random.integers(2**63))
        self._noise_rng = np.random.default_rng(sensor_seed)  # seeded with the episode
        self._draw_sensor_errors(sensor_seed)
        self._draw_friction(sensor_seed)
        self._elapsed = 0
        self._sensed.clear()
        obs, info = self._emit(self._sense()), self._info({})
        return obs, info

    def _draw_sensor_errors(self, sensor_seed: int) -> None:
        """The episode's wrist sensor bias and force drift rate (zero unless the protocol has them), from a
        stream of their own: the noise and everything else are drawn as without them."""
        cfg = self.config
        self._bias[:], self._drift[:] = 0.0, 0.0
        if self._sensor_errors:
            rng = np.random.default_rng([sensor_seed, 1])
            self._bias[OBS.force] = rng.uniform(-cfg.force_bias, cfg.force_bias, 3)
            self._bias[OBS.torque] = rng.uniform(-cfg.torque_bias, cfg.torque_bias, 3)
            self._drift[OBS.force] = rng.uniform(-cfg.force_drift, cfg.force_drift, 3)

    def _draw_friction(self, sensor_seed: int) -> None:
        """The episode's sliding friction of each part and connector, uniform in ``[friction_min,
        friction_max]`` (a contact takes the larger of its two bodies', MuJoCo's rule for geoms of one
        priority), from a stream of its own. The default (both at the model's 0.5) touches nothing."""
        low, high = self.config.friction_min, self.config.friction_max
        if low == high == SLIDING_FRICTION:
            return
        rng = np.random.default_rng([sensor_seed, 2])
        for ids in self.index.geoms.values():
            self.model.geom_friction[ids, 0] = rng.uniform(low, high)

    def _sense(self) -> np.ndarray:
        """What the sensors report now: the observation with the sensor's bias and drift, as it was
        ``latency`` control steps ago (at the start, the first one)."""
        obs = self._observe()
        if self._sensor_errors:
            seconds = self._elapsed / self.config.control_frequency
            obs = clamp(obs + self._bias + self._drift * seconds, -self._bound, self._bound).astype(
                np.float32
            )
        if not self._sensed:
            self._sensed.extend([obs] * self._sensed.maxlen)  # type: ignore[operator]
        self._sensed.append(obs)
        return self._sensed[0]

    def _plan(self, k: int) -> OperationPlan:
        plan = self._plans[k]
        assert plan is not None, f"operation {k} is not in this env's scene"
        return plan

    def _set_body(self, name: str, pose: Pose) -> None:
        if name in self.index.static:  # no joint: the model holds its pose
            b = self.index.bodies[name]
            self.model.body_pos[b], self.model.body_quat[b] = pose.t, quat(pose.R)
            return
        a = self.index.qadr[name]
        self.data.qpos[a : a + 3] = pose.t
        self.data.qpos[a + 3 : a + 7] = quat(pose.R)
        d = self.index.dadr[name]
        self.data.qvel[d : d + 6] = 0.0

    def _begin(self, k: int, fresh: bool) -> None:
        """Set up operation ``k``, in the lifecycle's named steps: let go, place the fixed component, grasp
        the held one, park the rest, set the contacts, place the gripper (an arm picks where it stands in this
        scene), all at the believed poses; then perturb the fixed component (the hidden error) and hold
        (fixture and grasp welds). ``fresh``: every body from its design pose (an episode's first operation);
        otherwise from the poses the earlier operations really left (errors carry on)."""
        plan = self._plan(k)
        actual = self._let_go()
        self._place_fixed(plan, actual, fresh)
        flange_at = self._grasp_held(plan, actual, fresh)
        others = self._park_others(plan, actual, fresh)
        self._set_contacts(plan, others)
        self._place_gripper(plan, flange_at)
        self._offset, self._spin = self._perturb_legally(plan)
        mujoco.mj_kinematics(self.model, self.data)
        self._hold(plan, others)
        mujoco.mj_forward(self.model, self.data)
        self._flange_start = self.gripper.flange_pose(self.data).R.copy()
        self._mechanics.begin(plan)
        self._op_steps = 0
        self._k = k

    def _let_go(self) -> dict[str, Pose]:
        """Release the fixture and grasp welds; the bodies' actual poses (connection welds stay)."""
        idx, data = self.index, self.data
        release(data, [*idx.fixture.values(), *idx.grasp.values()])
        mujoco.mj_kinematics(self.model, data)
        return {b: body_pose(data, idx.bodies[b]) for b in idx.bodies}

    def _place_fixed(self, plan: OperationPlan, actual: dict[str, Pose], fresh: bool) -> None:
        """The fixed component's reference body onto its design pose in this operation's frame, the rest of
        it keeping the relative pose it really has (errors of earlier operations stay): where the strategy
        believes it is. Sets the believed target."""
        design, W = self._design, plan.frame
        for group in welded_groups(self.index, self.data, list(plan.op.fixed)):
            anchor = plan.reference if plan.reference in group else group[0]
            move = W.compose(design[anchor]).compose(actual[anchor].inverse())
            for b in group:
                self._set_body(b, W.compose(design[b]) if fresh else move.compose(actual[b]))
        mujoco.mj_kinematics(self.model, self.data)
        self._believed_target = self.data.site_xpos[plan.pairs[0][0]].copy()

    def _perturb(self, plan: OperationPlan, spin_bound: float) -> tuple[np.ndarray, float]:
        """The hidden perturbation: the fixed component really is off its believed pose (a perception or
        fixturing error), by a uniform offset and a spin of up to ``spin_bound`` about the vertical through
        the believed target. Returns the offset and the spin."""
        rng = self.np_random
        offset = rng.uniform(-self.perturbation, self.perturbation, 3) if self.perturbation else np.zeros(3)
        c = self._believed_target
        spin = rng.uniform(-spin_bound, spin_bound) if spin_bound else 0.0
        error = Pose(np.eye(3), c + offset).compose(Pose(yaw(spin), np.zeros(3))).compose(Pose(np.eye(3), -c))
        for b in plan.op.fixed:
            self._set_body(b, error.compose(body_pose(self.data, self.index.bodies[b])))
        return offset, spin

    def _perturb_legally(self, plan: OperationPlan) -> tuple[np.ndarray, float]:
        """:meth:`_perturb`, drawn again while a spin puts the fixed component into the held one at the start
        (a chair's side frames turned into the seat lowered between them: a real cell would not start a part
        inside another), at most :data:`SPIN_DRAWS` times. Without a spin (the paper's protocol) one draw, no
        check: every such start is legal as it is (tested). The spin's bound (``rotation_perturbation``, and
        ``rotation_reach`` over the component's reach) is found once."""
        bound = self.rotation_perturbation
        if not bound:
            return self._perturb(plan, 0.0)
        if self.config.rotation_reach:  # of the believed pose: the same for every draw
            bound = min(bound, self.config.rotation_reach / self._fixed_radius(plan, self._believed_target))
        believed = {b: body_pose(self.data, self.index.bodies[b]) for b in plan.op.fixed}
        for draw in range(SPIN_DRAWS):
            offset, spin = self._perturb(plan, bound)
            mujoco.mj_fwdPosition(self.model, self.data)
            if self.data.ncon == 0 or draw == SPIN_DRAWS - 1:
                break
            for b, pose in believed.items():
                self._set_body(b, pose)
            mujoco.mj_kinematics(self.model, self.data)
        return offset, spin

    def _fixed_radius(self, plan: OperationPlan, centre: np.ndarray) -> float:
        """How far the fixed component reaches from the vertical through ``centre`` (m): the horizontal
        distance of its farthest collision point (a spin of ``a`` rad moves that point ``a`` times this)."""
        points = np.concatenate(
            [
                body_pose(self.data, self.index.bodies[b]).apply(bounding_points(self.task, b))
                for b in plan.op.fixed
            ]
        )
        return max(float(np.max(np.hypot(*(points[:, :2] - centre[:2]).T))), 1e-3)

    def _grasp_held(self, plan: OperationPlan, actual: dict[str, Pose], fresh: bool) -> np.ndarray:
        """The held component exactly where the gripper holds it, lifted above its aligned pose; returns
        where the flange goes (the held attachment's point, world)."""
        design, W = self._design, plan.frame
        lift = Pose(np.eye(3), np.array([0.0, 0.0, plan.lift]))
        nominal = lift.compose(W.compose(design[plan.grasp]))
        held_x, _ = self.task.graph.attachment(plan.op.pairs[0][1])
        move_held = nominal.compose(
            (W.compose(design[plan.grasp]) if fresh else actual[plan.grasp]).inverse()
        )
        for b in plan.op.held:
            self._set_body(b, move_held.compose(W.compose(design[b]) if fresh else actual[b]))
        return nominal.apply(held_x)

    def _park_others(self, plan: OperationPlan, actual: dict[str, Pose], fresh: bool) -> list[str]:
        """Everything the operation does not touch waits in the parking lot, each welded group 0.4 m from
        the last; returns those bodies."""
        op, W, design = plan.op, plan.frame, self._design
        others = [b for b in self.index.bodies if b not in op.fixed and b not in op.held]
        for i, group in enumerate(welded_groups(self.index, self.data, others)):
            anchor = W.compose(design[group[0]]) if fresh else actual[group[0]]
            shift = PARKING + np.array([0.4 * i, 0.0, 0.0]) - anchor.t
            for b in group:
                pose = W.compose(design[b]) if fresh else actual[b]
                self._set_body(b, Pose(pose.R, pose.t + shift))
        return others

    def _place_gripper(self, plan: OperationPlan, flange_at: np.ndarray) -> None:
        """The gripper's flange at ``flange_at``, reaching as far as the held component does; the cameras
        aimed (from the believed target only)."""
        model, data, idx = self.model, self.data, self.index
        mujoco.mj_kinematics(model, data)
        held = np.concatenate(
            [body_pose(data, idx.bodies[h]).apply(bounding_points(self.task, h)) for h in plan.op.held]
        )
        self.gripper.place(data, flange_at, reach=float(np.max(held[:, 2] - flange_at[2])))
        mujoco.mj_kinematics(model, data)
        points = self.gripper.flange_pose(data).inverse().apply(held)
        self._cameras.aim(flange_at, self._believed_target, plan.diameter, points, self.gripper.tip)

    def _hold(self, plan: OperationPlan, others: list[str]) -> None:
        """Fixture welds on the fixed and parked bodies (static ones need none), the grasp weld on the held
        component, each at the pose the bodies now have."""
        idx = self.index
        for b in [*plan.op.fixed, *others]:
            if b not in idx.static:
                set_weld(self.model, self.data, idx.fixture[b])
        set_weld(self.model, self.data, idx.grasp[plan.grasp])

    def _set_contacts(self, plan: OperationPlan, others: list[str]) -> None:
        """Who collides with whom during the operation (:data:`FIXED_BITS`...), the screw's lip contact until
        its thread catches, and MuJoCo's multiple contact points for a fastening."""
        model, idx, op = self.model, self.index, plan.op
        for b, bits in [
            *((b, FIXED_BITS) for b in op.fixed),
            *((b, HELD_BITS) for b in op.held),
            *((b, PARKED_BITS) for b in others),
        ]:
            model.geom_contype[idx.geoms[b]], model.geom_conaffinity[idx.geoms[b]] = bits
        if plan.screw is not None:  # the screw's tip meets its pilot hole's lip until the thread catches
            shank = idx.slots[plan.screw].shank
            model.geom_contype[shank] |= LIP_BIT
            model.geom_conaffinity[shank] |= LIP_BIT
        set_multiple_contact_points(model.opt, op.stage == "fastening")

    # ---- stepping ------------------------------------------------------------------------------------
    def step(self, action):
        action = self._checked_action(action)
        self._check_can_step()
        if self._fault:  # faulted at reset: the episode ends here, counted apart
            self._unstable = True
            return self._emit(None), 0.0, False, True, self._info(zero_terms())
        plan = self._plan(self._k)
        self._fault = self._simulate(action)
        if self._fault:
            self._unstable = True
            return self._emit(None), 0.0, False, True, self._info(zero_terms())
        return self._after_step(plan)

    def _checked_action(self, action: Any) -> np.ndarray:
        """``action`` as float64, or a TypeError / ValueError that says what is wrong with it."""
        kind = np.asarray(action).dtype.kind
        if kind not in "iuf":  # a bool, complex, string or object action is a caller's bug, not a command
            raise TypeError(
                f"action must hold real numbers (float or int), got dtype {np.asarray(action).dtype}"
            )
        action = np.asarray(action, dtype=np.float64)
        if action.shape != (ACTION_SIZE,):
            raise ValueError(f"action must have shape ({ACTION_SIZE},), got {action.shape}")
        if not np.all(np.isfinite(action)):
            raise ValueError(f"action must be finite, got {action}")
        return action

    def _check_can_step(self) -> None:
        if not self._reset_once:
            raise RuntimeError("call reset() before step()")
        if self._ended:
            raise RuntimeError("the episode has ended (terminated or truncated): call reset() before step()")
        if self._unstable:
            raise RuntimeError("the simulation went unstable; call reset()")

    def _simulate(self, action: np.ndarray) -> str:
        """One control step of the gripper's command; the simulator fault it caused ("" when none)."""
        self.gripper.command(self.data, clamp(action, -1.0, 1.0) * ACTION_SCALE)
        warnings_before = int(self.data.warning.number.sum())
        mujoco.mj_step(self.model, self.data, nstep=self.frame_skip)
        self._op_steps += 1
        return detect_fault(self.model, self.data, self.index, warnings_before)

    def _after_step(self, plan: OperationPlan):
        """The connections' state machines advanced, the step judged once (:meth:`_evaluate`), its reward,
        the end of the operation (the next one begun in full-task mode) or of the episode."""
        mech = self._mechanics
        poses = self._held_poses(plan)  # before the mechanics weld anything (a weld moves nothing)
        errors = pose_error(*poses, plan.axisymmetric)
        fastened_now = mech.update(plan, *errors)
        judged = self._evaluate(plan, errors)
        cfg = self.config
        terms = reward_terms(
            cfg.distance_weight,
            cfg.time_penalty,
            self._true_distance(plan),
            judged.rotation_error,
            mech.progress - mech.last_progress,
            fastened_now,
            judged.success,
        )
        reward = float(sum(terms.values()))
        terminated = truncated = False
        if judged.fastened:
            self._op_success[self._k] = judged.success  # before the info, which reports it
        info = self._info(terms, (judged.rotation_error, judged.translation_error), poses)
        if judged.fastened:
            info["is_success"] = judged.success
            if self.operation is not None or self._k == len(self._ops) - 1:
                terminated = True
            else:
                # the next operation begins: the errors and is_success are the ended one's, the operation's
                # brief (index, type, budget, ...) the next one's, which the observation belongs to
                self._begin(self._k + 1, fresh=False)
                info.update(self._operation_info())
        elif self._op_steps >= plan.budget:
            self._op_success[self._k] = False
            truncated = True
        self._elapsed += 1
        self._ended = terminated or truncated
        return self._emit(self._sense()), reward, terminated, truncated, info

    def _evaluate(self, plan: OperationPlan, errors: tuple[float, float] | None = None) -> Evaluation:
        """The current operation against its ground truth (``errors``: the held component's, if already
        measured this step): the one success rule of the env."""
        rot, trans = errors if errors is not None else self._held_error(plan)
        cfg = self.config
        fastened = self._mechanics.fastened(plan.op)
        success = (
            fastened and rot < cfg.success_rotation and trans < cfg.success_translation and not self._fault
        )
        return Evaluation(rot, trans, fastened, bool(success))

    # ---- observations and info -----------------------------------------------------------------------
    def _ground_truth(self, plan: OperationPlan) -> Pose:
        ref = body_pose(self.data, self.index.bodies[plan.reference])
        return ref.compose(self._design[plan.reference].inverse()).compose(self._design[plan.grasp])

    def _held_poses(self, plan: OperationPlan) -> tuple[Pose, Pose]:
        """The held component's actual pose and its ground truth (world)."""
        return body_pose(self.data, self.index.bodies[plan.grasp]), self._ground_truth(plan)

    def _held_error(self, plan: OperationPlan) -> tuple[float, float]:
        return pose_error(*self._held_poses(plan), plan.axisymmetric)

    def _true_distance(self, plan: OperationPlan) -> float:
        f, h = plan.pairs[0]
        return length(self.data.site_xpos[h] - self.data.site_xpos[f])

    def _observe(self) -> np.ndarray:
        plan = self._plan(self._k)
        flange = self.gripper.flange_pose(self.data)
        target = self._believed_target
        rotvec = rotation_vector(flange.R @ self._flange_start.T)
        onehot = np.zeros(3)
        onehot[OP_TYPES.index(plan.op.type)] = 1.0
        engaged = float(self._mechanics.screw_engaged(plan))
        obs = np.concatenate(
            [
                flange.t - target,
                rotvec,
                self.gripper.wrench(self.data),
                self.gripper.velocity(self.data),
                onehot,
                [self._mechanics.progress, engaged],
                self.gripper.joint_state(self.data),
            ]
        )
        if self.config.sensor_noise:
            obs = obs + self._noise_rng.normal(0.0, self._noise_std)
        return clamp(obs, -self._bound, self._bound).astype(np.float32)

    def _emit(self, state: np.ndarray | None) -> Any:
        """The observation of ``obs_mode`` from the state vector (None: a faulted step's, all zeros)."""
        if state is None:
            state = np.zeros(self._bound.size, dtype=np.float32)
        if not self.images.images:
            return state
        entries = self.observation_space.spaces  # type: ignore[attr-defined]
        if self._unstable:  # a faulted step sees nothing: blank images
            observed = {k: np.zeros(v.shape, v.dtype) for k, v in entries.items()}
        else:
            observed = self._cameras.observe(self.data)
        observed["state"] = state
        return {key: observed[key] for key in entries}  # the space's order

    def _info(
        self,
        terms: dict[str, float],
        errors: tuple[float, float] | None = None,
        poses: tuple[Pose, Pose] | None = None,
    ) -> dict[str, Any]:
        """The step's info (``errors`` and the held component's ``poses``, actual and true: this step's, if
        already measured)."""
        plan, states = self._plan(self._k), self._mechanics.states
        actual, truth = poses or self._held_poses(plan)
        rot_err, trans_err = errors or pose_error(actual, truth, plan.axisymmetric)
        return {
            **self._operation_info(),
            "rotation_error": rot_err,
            "translation_error": trans_err,
            "connections": {i: STATE_NAMES[s] for i, s in states[self._k].items()},
            "all_connections": {k: {i: STATE_NAMES[s] for i, s in v.items()} for k, v in states.items()},
            "held_attachment_error": self.data.site_xpos[plan.pairs[0][1]]
            - self.data.site_xpos[plan.pairs[0][0]],
            # the rotation vector (world) taking the held component's true orientation to its ground truth
            "held_rotation_error": rotation_vector(truth.R @ actual.R.T),
            "operation_success": dict(self._op_success),
            "screw_progress": self._mechanics.progress,
            "perturbation": self.perturbation,
            "hidden_offset": self._offset.copy(),
            "hidden_spin": self._spin,
            "sim_unstable": self._unstable,
            "sim_fault": self._fault,
            "reward_terms": terms,
            "is_success": False,
        }

    def _operation_info(self) -> dict[str, Any]:
        """What the info says of the operation the observation belongs to (public: the strategy's brief)."""
        plan = self._plan(self._k)
        return {
            "operation": self._k,
            "operation_type": plan.op.type,
            "operation_stage": plan.op.stage,
            "screw_pitch": plan.pitch,
            "step_budget": plan.budget,
            "attachment_diameter": plan.diameter,
            "insertion_depth": plan.depth,
        }

    @property
    def protocol(self) -> Protocol:
        """The protocol this env runs (:mod:`connector_envs.protocol`): its name, hash and settings."""
        return self._protocol

    def set_perturbation(self, value: float) -> None:
        """Change the hidden perturbation bound (m) from the next operation on (a training curriculum); the
        config and the protocol say so."""
        self._protocol = self._protocol.with_settings(perturbation=value)  # the config's checks
        self.config = replace(self.config, perturbation=self._protocol.perturbation)
        self.perturbation = self.config.perturbation

    def outcome(self) -> Outcome:
        """Where the current operation stands, from the ground truth: fastened, errors, success.

        Raises:
            RuntimeError: before the first ``reset()`` (there is no episode to judge).
        """
        self._check_reset("outcome")
        plan = self._plan(self._k)
        judged = self._evaluate(plan)
        return Outcome(
            plan.op.type,
            judged.fastened,
            judged.rotation_error,
            judged.translation_error,
            judged.success,
            self._fault,
        )

    def _check_reset(self, what: str) -> None:
        if not self._reset_once:
            raise RuntimeError(f"call reset() before {what}(): there is no episode yet")

    def operations_completed(self) -> int:
        """How many operations succeeded in the graph's order before the first that did not (or has not
        ended yet): a whole-assembly episode's progress (the assembly track). In a single-operation episode
        the earlier operations count, fastened as designed."""
        done = 0
        while self._op_success.get(done):
            done += 1
        return done

    def ground_truth(self) -> GroundTruth:
        """The current operation's ground truth (for runners and tests; strategies never see it).

        Raises:
            RuntimeError: before the first ``reset()``.
        """
        self._check_reset("ground_truth")
        plan = self._plan(self._k)
        rot, trans = self._held_error(plan)
        return GroundTruth(
            self._k,
            plan.grasp,
            plan.reference,
            self._offset.copy(),
            self._true_distance(plan),
            rot,
            trans,
            dict(self._mechanics.states[self._k]),
        )

    @property
    def current_operation(self) -> Operation:
        """The connection operation the episode is at."""
        return self._plan(self._k).op

    @property
    def max_episode_steps(self) -> int:
        """Steps an episode may take: the operation's budget, or for the full task the sum of all of them."""
        if self.operation is not None:
            return self._plan(self.operation).budget
        return sum(self._plan(k).budget for k in range(len(self._ops)))

    # ---- rendering -----------------------------------------------------------------------------------
    def _camera(self, name: str | None, camera_id: int | None) -> int:
        """The id of the rendering camera (-1: MuJoCo's free camera)."""
        names = [self.model.camera(i).name for i in range(self.model.ncam)]
        if name is not None:
            if name not in names:
                raise ValueError(f"unknown camera_name {name!r}; this model's cameras: {', '.join(names)}")
            return names.index(name)
        if camera_id is not None:
            if isinstance(camera_id, bool) or not isinstance(camera_id, int | np.integer):
                raise ValueError(f"camera_id must be an int, got {camera_id!r}")
            if not -1 <= camera_id < self.model.ncam:
                raise ValueError(
                    f"camera_id must be -1 (free camera) or 0..{self.model.ncam - 1} ({', '.join(names)}), "
                    f"got {camera_id}"
                )
            return int(camera_id)
        return self.index.camera

    def render(self):
        """An (height, width, 3) uint8 image (``rgb_array``), an (height, width) float32 depth in metres
        (``depth_array``), or None after updating the viewer window (``human``) or without a mode."""
        if self.render_mode in ("rgb_array", "depth_array"):
            if self._renderer is None:
                vis = self.model.vis.global_  # the offscreen buffer must hold the image asked for
                vis.offwidth, vis.offheight = max(vis.offwidth, self.width), max(vis.offheight, self.height)
                self._renderer = mujoco.Renderer(self.model, self.height, self.width)
                if self.render_mode == "depth_array":
                    self._renderer.enable_depth_rendering()
            self._renderer.update_scene(self.data, camera=self.camera)
            image = self._renderer.render().copy()
            return image.astype(np.float32) if self.render_mode == "depth_array" else image
        if self.render_mode == "human":
            if self._viewer is None:
                from mujoco import viewer

                self._viewer = viewer.launch_passive(self.model, self.data)
            self._viewer.sync()
        return None

    def close(self):
        self._cameras.close()
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
        if self._viewer is not None:
            self._viewer.close()
            self._viewer = None


class NoDisplayError(ConnectorEnvsError, RuntimeError):
    """``render_mode="human"`` on a machine without a display."""


def has_display() -> bool:
    """Whether a window can open: on Linux and the BSDs an X11 or Wayland display must be set."""
    if sys.platform.startswith(("linux", "freebsd", "openbsd")):
        return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))
    return True


def make_registered(**kwargs: Any) -> gym.Env:
    """The entry point of the registered ids: the env in a ``TimeLimit`` of its own budget (so that
    ``spec.max_episode_steps`` is the operation's when ``operation`` is given)."""
    env = AssemblyEnv(**kwargs)
    return gym.wrappers.TimeLimit(env, env.max_episode_steps)
