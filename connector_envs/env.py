"""One Gymnasium environment class for every task, driven by its assembly graph."""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from typing import Any, ClassVar, NamedTuple

import gymnasium as gym
import mujoco
import numpy as np
from gymnasium import spaces

from .alignment import Pose, connector_poses, shortest_arc
from .graph import Operation
from .gripper import FloatingGripper, GripperConfig
from .mechanics import (
    ENGAGE_ANGLE,
    ENGAGE_AXIAL,
    ENGAGE_LATERAL,
    FASTEN_TOLERANCE,
    SEAT_ANGLE,
    SEAT_AXIAL,
    SEAT_LATERAL,
    SEAT_STEPS,
    SEAT_TRANSLATION,
    SETTLED_MOTION,
    SUCCESS_ROTATION,
    SUCCESS_TRANSLATION,
    State,
    body_pose,
    pair_error,
    pose_error,
    release,
    set_weld,
)
from .model import quat
from .scene import PARKING, build_model
from .task import TASKS, Task, load_task

#: Per-step action limits: translation (m), roll / pitch (rad), yaw (rad; yaw < 0 tightens a screw).
MAX_TRANSLATION = 0.002
MAX_TILT = 0.02
MAX_YAW = 0.3
OP_TYPES = ("mortise_tenon", "dowel", "screw")
OBS_SIZE = 23
#: Index of the "screw engaged" flag (0 or 1) in the observation.
SCREW_ENGAGED = 22
#: Observation bounds (values are clipped to them): m, rad, N, N m, m/s, rad/s, flags.
OBS_BOUND = np.array([5.0] * 3 + [np.pi] * 3 + [1000.0] * 6 + [50.0] * 6 + [1.0] * 5, dtype=np.float32)
#: Step budgets per operation, at the default 20 Hz control.
INSERTION_BUDGET = 400
SCREW_BUDGET = 600
#: Default weight of the dense distance reward: -1 per cm of distance to the target, per step.
DISTANCE_WEIGHT = 100.0
#: Contact classes while an operation runs: fixed bodies collide only with held ones, held ones with
#: fixed ones and the table; parked bodies with nothing.
FIXED_BITS, HELD_BITS, PARKED_BITS, TABLE_BITS = (1, 2), (2, 1), (0, 0), (0, 2)


def _rotation_vector(R: np.ndarray) -> np.ndarray:
    """Axis times angle (rad) of a rotation matrix."""
    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, R.ravel())
    v = np.zeros(3)
    mujoco.mju_quat2Vel(v, q, 1.0)
    return v


class Outcome(NamedTuple):
    """The state of an operation against its ground truth (see :meth:`AssemblyEnv.outcome`)."""

    operation_type: str
    fastened: bool
    rotation_error: float
    translation_error: float
    success: bool


@dataclass
class _OpPlan:
    op: Operation
    grasp: str  # body the gripper holds
    reference: str  # fixed body the held component's ground truth is relative to
    pairs: list[tuple[int, int]]  # (fixed site, held site) ids
    frame: Pose  # world <- design for this operation (fixed component on the table, axis up)
    lift: float  # how far above its aligned pose the held component starts
    budget: int
    axisymmetric: bool
    screw: str | None  # instance id for a fastening
    screw_tip: float  # distance from the shank point to the tip (m)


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
    ``Box(-bound, bound, (23,), float32)`` (values clipped to ``OBS_BOUND``):

    | index | meaning |
    |---|---|
    | 0-2 | believed held attachment minus its target (m, world): from the gripper, without the hidden offset |
    | 3-5 | gripper rotation since the operation started (rotation vector, rad) |
    | 6-11 | force (N) and torque (N m) at the wrist, flange frame |
    | 12-17 | gripper joint velocities (m/s, rad/s) |
    | 18-20 | operation type one-hot: mortise-tenon, dowel, screw |
    | 21 | screw progress (0 to 1) |
    | 22 | screw engaged (0 or 1) |

    ## Rewards
    ``-distance_weight * dist - rot_err - time_penalty + 5 * d(screw progress) + 2 on fastening + 10 on
    success``, where ``dist`` is the true distance (m) of the held attachment to its target and ``rot_err``
    the held component's rotation error (rad). The defaults (``distance_weight`` 100 per m, i.e. -1 per cm,
    ``time_penalty`` 0) give a dense reward; ``distance_weight=0`` with a ``time_penalty`` gives one that
    only counts steps until success (the shipped screw policy was trained with it; docs/rl.md). The terms
    are in ``info["reward_terms"]``.

    ## Starting State
    The held component starts ``start_height`` (2 cm; screws: their length + 2 cm, so the tip is 2 cm above
    the hole) above its aligned pose along world z, offset by a hidden uniform perturbation of
    ``perturbation`` (3 mm) per axis: an unknown offset of the part in the gripper. ``info`` has the truth.

    ## Episode End
    Full-task mode (``operation=None``) walks through every operation; it terminates after the last one
    and truncates when an operation runs out of its step budget (400 steps, screws 600). With
    ``operation=k`` the episode is that one operation (earlier ones already fastened) and terminates when
    its connections are fastened. An operation succeeds when all its connections are fastened and the held
    component is within 0.05 rad and 0.2 mm of its ground-truth pose (``info["is_success"]``). A simulation
    that goes unstable truncates with ``info["sim_unstable"] = True``; ``reset`` recovers.

    ## Arguments
    ``task``, ``operation``, ``perturbation`` (m), ``rotation_perturbation`` (rad, about the vertical),
    ``start_height`` (m), ``timestep`` (s), ``control_frequency`` (Hz), ``insertion_budget``,
    ``screw_budget`` (steps), ``success_rotation`` (rad), ``success_translation`` (m), ``distance_weight``
    (reward per m of distance), ``time_penalty`` (reward per step), ``render_mode``
    (``"rgb_array"`` or ``"human"``), ``width``, ``height``.

    ## Version History
    * v0: initial release.
    """

    metadata: ClassVar[dict[str, Any]] = {"render_modes": ["human", "rgb_array"], "render_fps": 20}

    def __init__(
        self,
        task: str | Task = "chair",
        operation: int | None = None,
        perturbation: float = 0.003,
        rotation_perturbation: float = 0.0,
        start_height: float = 0.02,
        timestep: float = 0.002,
        control_frequency: float = 20.0,
        insertion_budget: int = INSERTION_BUDGET,
        screw_budget: int = SCREW_BUDGET,
        success_rotation: float = SUCCESS_ROTATION,
        success_translation: float = SUCCESS_TRANSLATION,
        distance_weight: float = DISTANCE_WEIGHT,
        time_penalty: float = 0.0,
        render_mode: str | None = None,
        width: int = 480,
        height: int = 360,
    ):
        if isinstance(task, str) and task not in TASKS:
            raise ValueError(f"unknown task {task!r}; valid tasks: {', '.join(TASKS)} (or a Task)")
        self.task = load_task(task) if isinstance(task, str) else task
        self._ops = self.task.graph.operations()
        if operation is not None and (
            isinstance(operation, bool)
            or not isinstance(operation, int | np.integer)
            or not 0 <= operation < len(self._ops)
        ):
            raise ValueError(
                f"operation must be None (full task) or an int in [0, {len(self._ops) - 1}], got {operation!r}"
            )
        for name, value in (
            ("perturbation", perturbation),
            ("rotation_perturbation", rotation_perturbation),
            ("start_height", start_height),
            ("distance_weight", distance_weight),
            ("time_penalty", time_penalty),
        ):
            if not (math.isfinite(value) and value >= 0):
                raise ValueError(f"{name} must be a finite number >= 0, got {value!r}")
        for name, value in (
            ("timestep", timestep),
            ("control_frequency", control_frequency),
            ("success_rotation", success_rotation),
            ("success_translation", success_translation),
        ):
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be a finite number > 0, got {value!r}")
        frame_skip = round(1.0 / (control_frequency * timestep))
        if frame_skip < 1 or abs(frame_skip * timestep * control_frequency - 1.0) > 1e-6:
            raise ValueError(
                f"1 / control_frequency must be a whole number of timesteps; got {control_frequency} Hz "
                f"at {timestep} s"
            )
        for name, value in (("insertion_budget", insertion_budget), ("screw_budget", screw_budget)):
            if not (isinstance(value, int) and value > 0):
                raise ValueError(f"{name} must be a positive int, got {value!r}")
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(
                f"render_mode must be one of {self.metadata['render_modes']} or None, got {render_mode!r}"
            )
        self.operation = None if operation is None else int(operation)
        self.perturbation, self.rotation_perturbation = float(perturbation), float(rotation_perturbation)
        self.start_height = float(start_height)
        self.distance_weight, self.time_penalty = float(distance_weight), float(time_penalty)
        self.frame_skip = frame_skip
        self.success_rotation, self.success_translation = float(success_rotation), float(success_translation)
        self.render_mode, self.width, self.height = render_mode, width, height
        self.metadata = {**self.metadata, "render_fps": round(control_frequency)}

        heaviest = max(p.inertial.mass for p in self.task.parts.values())
        extent = float(np.ptp(np.array([p.pose.t for p in self.task.parts.values()]), axis=0).max())
        self.gripper = FloatingGripper(
            GripperConfig(), held_mass=heaviest, visual_scale=float(np.clip(extent / 0.4, 0.1, 1.0))
        )
        self.model, self.index = build_model(self.task, self.gripper, timestep)
        self.data = mujoco.MjData(self.model)
        idx = self.index
        for body in idx.bodies.values():
            self.model.body_gravcomp[body] = 1.0  # the gripper carries, the fixture holds
        self.model.geom_contype[idx.table], self.model.geom_conaffinity[idx.table] = TABLE_BITS
        self._design = self._design_poses()
        self._plans = [self._plan(op, insertion_budget, screw_budget) for op in self._ops]
        catalogue = self.task.graph.connector_by_id
        self._pitch = [
            (catalogue[op.connector].pitch or 0.0) if op.stage == "fastening" and op.connector else 0.0
            for op in self._ops
        ]
        self.action_space = spaces.Box(-1.0, 1.0, (6,), dtype=np.float32)
        self.observation_space = spaces.Box(-OBS_BOUND, OBS_BOUND, dtype=np.float32)
        self._scale = np.array([MAX_TRANSLATION] * 3 + [MAX_TILT, MAX_TILT, MAX_YAW])
        self._renderer: mujoco.Renderer | None = None
        self._viewer: Any = None
        self._k = 0

    # ---- planning (once) -----------------------------------------------------------------------------
    def _design_poses(self) -> dict[str, Pose]:
        parts = {pid: p.pose for pid, p in self.task.parts.items()}
        return {**parts, **connector_poses(self.task.graph, parts)}

    def _points(self, body: str) -> np.ndarray:
        """Points that bound a body's collision geometry (its frame), for resting it on the table."""
        g = self.task.graph
        if body in self.task.parts:
            c = self.task.parts[body].collision
            pts = [
                c.boxes[:, :3] + np.array(s) * c.boxes[:, 3:] for s in itertools.product((-1, 1), repeat=3)
            ]
            pts += [c.cylinders[:, :3] + s * c.cylinders[:, 3:6] * c.cylinders[:, 7:8] for s in (-1, 1)]
            pts += list(c.convex)
            return np.concatenate([np.reshape(p, (-1, 3)) for p in pts if np.size(p)])
        spec = g.connector_by_id[g.instance_by_id[body].connector or ""]
        return np.array([[0, 0, -spec.length], [0, 0, spec.length]], dtype=float)

    def _plan(self, op: Operation, insertion_budget: int, screw_budget: int) -> _OpPlan:
        g, design = self.task.graph, self._design
        fixed_ref, held_ref = op.pairs[0]
        if op.stage == "insertion" and fixed_ref.part in g.instance_by_id:  # onto dowels: their host part
            inst = g.instance_by_id[fixed_ref.part]
            reference = next(r.part for r in (inst.attachment_1, inst.attachment_2) if r.part in op.fixed)
        else:
            reference = fixed_ref.part
        x, n = g.attachment(fixed_ref)
        normal = design[fixed_ref.part].rotate(n)
        R = shortest_arc(normal, [0.0, 0.0, 1.0])
        target = R @ design[fixed_ref.part].apply(x)
        lowest = min(
            float((self._points(b) @ (R @ design[b].R).T + R @ design[b].t)[:, 2].min()) for b in op.fixed
        )
        frame = Pose(R, np.array([-target[0], -target[1], -lowest]))
        screw = op.instances[0] if op.stage == "fastening" else None
        tip, lift = 0.0, self.start_height
        if screw is not None:
            inst = g.instance_by_id[screw]
            length = g.connector_by_id[inst.connector or ""].length
            clamp = (
                g.part_by_id[inst.attachment_2.part].attachment_by_id[inst.attachment_2.point].depth or 0.0
            )
            tip, lift = length - clamp, length + self.start_height
        pairs = [(self.index.sites[str(a)], self.index.sites[str(b)]) for a, b in op.pairs]
        return _OpPlan(
            op,
            held_ref.part,
            reference,
            pairs,
            frame,
            lift,
            screw_budget if screw else insertion_budget,
            held_ref.part in g.instance_by_id,
            screw,
            tip,
        )

    # ---- episode -------------------------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        mujoco.mj_resetData(self.model, self.data)
        self.data.eq_active[self.index.all_welds] = 0
        self._states = {op.index: dict.fromkeys(op.instances, State.FREE) for op in self._ops}
        self._op_success: dict[int, bool] = {}
        self._unstable = False
        self._k = 0 if self.operation is None else self.operation
        self._fasten_earlier(self._k)
        self._begin(self._k, fresh=True)
        obs, info = self._observe(), self._info({})
        return obs, info

    def _op_welds(self, op: Operation) -> list[int]:
        """Connection welds an operation creates when its connections are fastened."""
        g = self.task.graph
        pairs = {frozenset((a.part, b.part)) for a, b in op.pairs}
        for a, b in op.pairs:
            if op.stage == "insertion" and a.part in g.instance_by_id:  # onto a dowel: part to part too
                inst = g.instance_by_id[a.part]
                host = inst.attachment_1.part if inst.attachment_2.part == b.part else inst.attachment_2.part
                pairs.add(frozenset((host, b.part)))
        if op.stage == "fastening":
            inst = g.instance_by_id[op.instances[0]]
            pairs |= {
                frozenset((inst.id, inst.attachment_2.part)),
                frozenset((inst.attachment_1.part, inst.attachment_2.part)),
            }
        return [self.index.pair_weld[p] for p in sorted(pairs, key=sorted)]

    def _fasten_earlier(self, k: int) -> None:
        """Single-operation episodes: everything before operation ``k`` is fastened exactly as designed."""
        for op in self._ops[:k]:
            for eq in self._op_welds(op):
                b1, b2 = self.model.eq_obj1id[eq], self.model.eq_obj2id[eq]
                n1, n2 = self.model.body(b1).name, self.model.body(b2).name
                set_weld(self.model, self.data, eq, self._design[n1], self._design[n2])
            self._states[op.index] = dict.fromkeys(op.instances, State.FASTENED)
            self._op_success[op.index] = True

    def _set_body(self, name: str, pose: Pose) -> None:
        a = self.index.qadr[name]
        self.data.qpos[a : a + 3] = pose.t
        self.data.qpos[a + 3 : a + 7] = quat(pose.R)
        d = self.index.dadr[name]
        self.data.qvel[d : d + 6] = 0.0

    def _components(self, bodies: list[str]) -> list[list[str]]:
        """Groups of bodies held together by active connection welds."""
        active = [p for p, eq in self.index.pair_weld.items() if self.data.eq_active[eq]]
        left, groups = set(bodies), []
        while left:
            group, frontier = set(), [sorted(left)[0]]
            while frontier:
                b = frontier.pop()
                if b in group:
                    continue
                group.add(b)
                frontier += [o for p in active if b in p for o in p if o != b and o in left]
            left -= group
            groups.append(sorted(group))
        return groups

    def _begin(self, k: int, fresh: bool) -> None:
        """Set up operation ``k``: fixture the fixed component, grasp the held one, park the rest."""
        plan, idx, data, model = self._plans[k], self.index, self.data, self.model
        op = plan.op
        release(data, [*idx.fixture.values(), *idx.grasp.values()])
        mujoco.mj_kinematics(model, data)
        actual = {b: body_pose(data, idx.bodies[b]) for b in idx.bodies}
        design, W = self._design, plan.frame
        # Fixed component: the reference body lands on its design pose in this operation's frame; the rest
        # keeps the relative pose it really has (errors of earlier operations stay).
        for group in self._components(list(op.fixed)):
            anchor = plan.reference if plan.reference in group else group[0]
            move = W.compose(design[anchor]).compose(actual[anchor].inverse())
            for b in group:
                self._set_body(b, W.compose(design[b]) if fresh else move.compose(actual[b]))
        # Held component: lifted above its aligned pose, plus the hidden offset in the gripper.
        rng = self.np_random
        offset = rng.uniform(-self.perturbation, self.perturbation, 3) if self.perturbation else np.zeros(3)
        spin = (
            rng.uniform(-self.rotation_perturbation, self.rotation_perturbation)
            if self.rotation_perturbation
            else 0.0
        )
        lift = Pose(np.eye(3), np.array([0.0, 0.0, plan.lift]))
        nominal = lift.compose(W.compose(design[plan.grasp]))
        held_x, _ = self.task.graph.attachment(op.pairs[0][1])
        flange_at = nominal.apply(held_x)
        c, s = math.cos(spin), math.sin(spin)
        wiggle = Pose(np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]]), np.zeros(3))
        about = Pose(np.eye(3), flange_at).compose(wiggle).compose(Pose(np.eye(3), -flange_at))
        true_grasp = Pose(np.eye(3), offset).compose(about).compose(nominal)
        move_held = true_grasp.compose(
            (W.compose(design[plan.grasp]) if fresh else actual[plan.grasp]).inverse()
        )
        for b in op.held:
            self._set_body(b, move_held.compose(W.compose(design[b]) if fresh else actual[b]))
        # Everything else waits in the parking lot, welded where it stands.
        others = [b for b in idx.bodies if b not in op.fixed and b not in op.held]
        for i, group in enumerate(self._components(others)):
            anchor = W.compose(design[group[0]]) if fresh else actual[group[0]]
            shift = PARKING + np.array([0.4 * i, 0.0, 0.0]) - anchor.t
            for b in group:
                pose = W.compose(design[b]) if fresh else actual[b]
                self._set_body(b, Pose(pose.R, pose.t + shift))
        self.gripper.place(data, flange_at)
        mujoco.mj_kinematics(model, data)
        for b in [*op.fixed, *others]:
            set_weld(model, data, idx.fixture[b])
        set_weld(model, data, idx.grasp[plan.grasp])
        for b, bits in [
            *((b, FIXED_BITS) for b in op.fixed),
            *((b, HELD_BITS) for b in op.held),
            *((b, PARKED_BITS) for b in others),
        ]:
            model.geom_contype[idx.geoms[b]], model.geom_conaffinity[idx.geoms[b]] = bits
        mujoco.mj_forward(model, data)
        self._flange_start = self.gripper.flange_pose(data).R.copy()
        self._offset = offset
        self._seated_steps = 0
        self._last_held = data.xpos[idx.bodies[plan.grasp]].copy()
        self._op_steps = 0
        self._progress = 0.0
        self._screw_start = 0.0
        self._k = k

    # ---- stepping ------------------------------------------------------------------------------------
    def step(self, action):
        action = np.asarray(action, dtype=np.float64)
        if action.shape != (6,):
            raise ValueError(f"action must have shape (6,), got {action.shape}")
        if not np.all(np.isfinite(action)):
            raise ValueError(f"action must be finite, got {action}")
        if self._unstable:
            raise RuntimeError("the simulation went unstable; call reset()")
        plan = self._plans[self._k]
        self.gripper.command(self.data, np.clip(action, -1.0, 1.0) * self._scale)
        warnings_before = int(self.data.warning.number.sum())
        mujoco.mj_step(self.model, self.data, nstep=self.frame_skip)
        self._op_steps += 1
        if int(self.data.warning.number.sum()) > warnings_before or not np.all(np.isfinite(self.data.qpos)):
            self._unstable = True
            info = self._info(
                {"dist": 0.0, "rotation": 0.0, "time": 0.0, "progress": 0.0, "fastened": 0.0, "success": 0.0}
            )
            return np.zeros(OBS_SIZE, dtype=np.float32), 0.0, False, True, info
        rot_err, trans_err = self._held_error(plan)  # welding below does not move anything
        fastened_now = self._update_connections(plan, rot_err, trans_err)
        done = all(s == State.FASTENED for s in self._states[self._k].values())
        success = done and rot_err < self.success_rotation and trans_err < self.success_translation
        terms = {
            "dist": -self.distance_weight * self._true_distance(plan),
            "rotation": -rot_err,
            "time": -self.time_penalty,
            "progress": 5.0 * (self._progress - self._last_progress),
            "fastened": 2.0 if fastened_now else 0.0,
            "success": 10.0 if success else 0.0,
        }
        reward = float(sum(terms.values()))
        terminated = truncated = False
        if done:
            self._op_success[self._k] = bool(success)
        info = self._info(terms, (rot_err, trans_err))
        if done:
            info["is_success"] = bool(success)
            if self.operation is not None or self._k == len(self._ops) - 1:
                terminated = True
            else:
                self._begin(self._k + 1, fresh=False)
        elif self._op_steps >= plan.budget:
            self._op_success[self._k] = False
            truncated = True
        return self._observe(), reward, terminated, truncated, info

    def _update_connections(self, plan: _OpPlan, rot: float, trans: float) -> bool:
        """Advance the state machines of the current operation; True when it became fastened this step."""
        self._last_progress = self._progress
        op, data, model = plan.op, self.data, self.model
        states = self._states[op.index]
        if all(s == State.FASTENED for s in states.values()):
            return False
        if plan.screw is not None:
            return self._update_screw(plan)
        errors = [pair_error(data, f, h) for f, h in plan.pairs]
        now = data.xpos[self.index.bodies[plan.grasp]].copy()
        settled = float(np.linalg.norm(now - self._last_held)) < SETTLED_MOTION
        self._last_held = now
        seated = (
            all(abs(a) < SEAT_AXIAL and lat < SEAT_LATERAL and ang < SEAT_ANGLE for a, lat, ang in errors)
            and trans < SEAT_TRANSLATION
            and rot < SEAT_ANGLE
            and settled
        )
        for i, (a, lat, _) in zip(op.instances, errors, strict=False):
            states[i] = State.SEATED if seated else (State.ENGAGED if a < 0.01 and lat < 1e-3 else State.FREE)
        self._seated_steps = self._seated_steps + 1 if seated else 0
        if self._seated_steps < SEAT_STEPS:
            return False
        for eq in self._op_welds(op):
            set_weld(model, data, eq)
        self._states[op.index] = dict.fromkeys(op.instances, State.FASTENED)
        return True

    def _update_screw(self, plan: _OpPlan) -> bool:
        idx, data, model = self.index, self.data, self.model
        screw = plan.screw
        assert screw is not None
        slot = idx.slots[screw]
        states = self._states[plan.op.index]
        if states[screw] == State.FREE:
            axial, lateral, angle = pair_error(data, *plan.pairs[0])
            if axial - plan.screw_tip <= ENGAGE_AXIAL and lateral < ENGAGE_LATERAL and angle < ENGAGE_ANGLE:
                self._engage(plan, max(axial, 0.0))
            return False
        theta = data.qpos[slot.hinge_qadr]
        self._progress = (
            float(np.clip(1.0 - theta / self._screw_start, 0.0, 1.0)) if self._screw_start else 1.0
        )
        if theta < -FASTEN_TOLERANCE:
            return False
        release(data, [slot.weld])
        for eq in self._op_welds(plan.op):
            set_weld(model, data, eq)
        states[screw] = State.FASTENED
        self._progress = 1.0
        return True

    def _engage(self, plan: _OpPlan, height: float) -> None:
        """Thread catches: slot joints set so the screw is ``height`` above fully driven, screw welded to
        the slot keeping its spin and height (centred onto the hole axis)."""
        idx, data, model = self.index, self.data, self.model
        slot = idx.slots[plan.screw or ""]
        data.qpos[slot.slide_qadr] = -height
        data.qpos[slot.hinge_qadr] = -height * slot.coupling
        data.qvel[[slot.slide_dadr, slot.hinge_dadr]] = 0.0
        mujoco.mj_kinematics(model, data)
        slot_pose = body_pose(data, slot.body)
        rel = slot_pose.inverse().compose(body_pose(data, idx.bodies[plan.screw or ""]))
        phi = math.atan2(rel.R[1, 0], rel.R[0, 0])
        c, s = math.cos(phi), math.sin(phi)
        on_axis = slot_pose.compose(Pose(np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]]), np.zeros(3)))
        set_weld(model, data, slot.weld, slot_pose, on_axis)
        # The screwdriver seats in the head: the tool axis moves onto the screw's axis (the gripper moves,
        # the screw does not), so turning the tool turns the screw about its own axis.
        self.gripper.shift(data, on_axis.t - self.gripper.flange_pose(data).t, axes=(0, 1))
        mujoco.mj_kinematics(model, data)
        set_weld(model, data, idx.grasp[plan.grasp])
        self._screw_start = float(data.qpos[slot.hinge_qadr])
        self._states[plan.op.index][plan.screw or ""] = State.ENGAGED

    # ---- observations and info -----------------------------------------------------------------------
    def _ground_truth(self, plan: _OpPlan) -> Pose:
        ref = body_pose(self.data, self.index.bodies[plan.reference])
        return ref.compose(self._design[plan.reference].inverse()).compose(self._design[plan.grasp])

    def _held_error(self, plan: _OpPlan) -> tuple[float, float]:
        actual = body_pose(self.data, self.index.bodies[plan.grasp])
        return pose_error(actual, self._ground_truth(plan), plan.axisymmetric)

    def _rotation_error_vector(self, plan: _OpPlan) -> np.ndarray:
        """Rotation vector (world) taking the held component's true orientation to its ground truth."""
        actual = body_pose(self.data, self.index.bodies[plan.grasp]).R
        return _rotation_vector(self._ground_truth(plan).R @ actual.T)

    def _true_distance(self, plan: _OpPlan) -> float:
        f, h = plan.pairs[0]
        return float(np.linalg.norm(self.data.site_xpos[h] - self.data.site_xpos[f]))

    def _observe(self) -> np.ndarray:
        plan = self._plans[self._k]
        flange = self.gripper.flange_pose(self.data)
        target = self.data.site_xpos[plan.pairs[0][0]]
        rotvec = _rotation_vector(flange.R @ self._flange_start.T)
        onehot = np.zeros(3)
        onehot[OP_TYPES.index(plan.op.type)] = 1.0
        engaged = float(plan.screw is not None and self._states[self._k][plan.screw] >= State.ENGAGED)
        obs = np.concatenate(
            [
                flange.t - target,
                rotvec,
                self.gripper.wrench(self.data),
                self.gripper.velocity(self.data),
                onehot,
                [self._progress, engaged],
            ]
        )
        return np.clip(obs, -OBS_BOUND, OBS_BOUND).astype(np.float32)

    def _info(self, terms: dict[str, float], errors: tuple[float, float] | None = None) -> dict[str, Any]:
        plan = self._plans[self._k]
        rot_err, trans_err = errors or self._held_error(plan)
        return {
            "operation": self._k,
            "operation_type": plan.op.type,
            "operation_stage": plan.op.stage,
            "rotation_error": rot_err,
            "translation_error": trans_err,
            "connections": {i: s.name.lower() for i, s in self._states[self._k].items()},
            "all_connections": {
                k: {i: s.name.lower() for i, s in v.items()} for k, v in self._states.items()
            },
            "held_attachment_error": self.data.site_xpos[plan.pairs[0][1]]
            - self.data.site_xpos[plan.pairs[0][0]],
            "held_rotation_error": self._rotation_error_vector(plan),
            "operation_success": dict(self._op_success),
            "screw_progress": self._progress,
            "screw_pitch": self._pitch[self._k],
            "step_budget": plan.budget,
            "hidden_offset": self._offset.copy(),
            "sim_unstable": self._unstable,
            "reward_terms": terms,
            "is_success": False,
        }

    def set_perturbation(self, value: float) -> None:
        """Change the hidden perturbation bound (m) from the next operation on (a training curriculum)."""
        if not (math.isfinite(value) and value >= 0):
            raise ValueError(f"perturbation must be a finite number >= 0, got {value!r}")
        self.perturbation = float(value)

    def outcome(self) -> Outcome:
        """Where the current operation stands, from the ground truth: fastened, errors, success."""
        plan = self._plans[self._k]
        rot, trans = self._held_error(plan)
        fastened = all(s == State.FASTENED for s in self._states[self._k].values())
        success = fastened and rot < self.success_rotation and trans < self.success_translation
        return Outcome(plan.op.type, fastened, rot, trans, bool(success))

    # ---- helpers for oracles and tests ---------------------------------------------------------------
    @property
    def current_operation(self) -> Operation:
        return self._plans[self._k].op

    # ---- rendering -----------------------------------------------------------------------------------
    def render(self):
        if self.render_mode == "rgb_array":
            if self._renderer is None:
                self._renderer = mujoco.Renderer(self.model, self.height, self.width)
            self._renderer.update_scene(self.data, camera=self.index.camera)
            return self._renderer.render().copy()
        if self.render_mode == "human":
            if self._viewer is None:
                from mujoco import viewer

                self._viewer = viewer.launch_passive(self.model, self.data)
            self._viewer.sync()
        return None

    def close(self):
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
        if self._viewer is not None:
            self._viewer.close()
            self._viewer = None
