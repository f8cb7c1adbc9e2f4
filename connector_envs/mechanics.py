"""Connection mechanics: per connection instance ``free -> engaged -> seated -> fastened``.

* Mortise-tenon and dowel: *seated* when every held attachment is within :data:`SEAT_AXIAL` of full
  depth, :data:`SEAT_LATERAL` of the hole axis and :data:`SEAT_ANGLE` of the axis direction, the held
  component within :data:`SEAT_TRANSLATION` / :data:`SEAT_ANGLE` of its pose relative to the fixed one,
  and it has stopped moving (:data:`SETTLED_MOTION`), for :data:`SEAT_STEPS` consecutive control steps;
  then a weld freezes the pose the two bodies actually have (nothing is moved): *fastened*.
* Screw: *engaged* when its tip is pressed into the pilot hole's mouth: the tip inside the thread's lip (the
  root circle, :func:`~connector_envs.model.add_thread_lip`), the shank pressing on the lip with an axial
  force of at least :data:`ENGAGE_FORCE`, the axis within :data:`ENGAGE_ANGLE`. A screw hovering over the
  mouth, or resting beside it, never catches. The screw is then welded to its slot, whose hinge and slide
  are coupled by the pitch, so it can only turn about the hole axis and advances only as it turns, and its
  shank stops colliding (the thread cuts its way); the weld centres the tip onto the axis by at most the
  chamfer's reach (:func:`~connector_envs.model.thread_capture`: 0.36 mm for a 4 mm screw), the lateral
  offset the tip could have and still be inside the lip. Turned the wrong way a full turn (:data:`BACK_OUT_TURN`)
  past where its thread caught, it is *free* again. It is *fastened* when the slot hinge reaches its limit (head down, within
  :data:`FASTEN_TOLERANCE`): lock welds join it to both parts and the gripper lets go of it (the bit
  leaves the head), so turning on changes nothing.

The trigger thresholds are looser than or equal to the success thresholds, and both errors are reported.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from enum import IntEnum
from typing import TYPE_CHECKING

import mujoco
import numpy as np

from .geometry import Pose, clamp_scalar, length, yaw
from .graph import Operation
from .gripper import FloatingGripper
from .model import SceneIndex, Slot
from .welds import body_pose, release, set_weld

if TYPE_CHECKING:
    from .planning import OperationPlan

SEAT_AXIAL = 0.5e-3  # m
SEAT_LATERAL = 0.5e-3  # m
SEAT_ANGLE = 0.05  # rad
SEAT_STEPS = 3
SEAT_TRANSLATION = 0.5e-3  # m, held component against its pose relative to the fixed one
SETTLED_MOTION = 0.05e-3  # m per control step: the held component has stopped moving
#: Axial force (N) of the shank on the thread's lip that makes the thread catch: a pressed screw, not a
#: touch (the searches detect contact at 2 N and press at ~12 N).
ENGAGE_FORCE = 5.0
ENGAGE_ANGLE = 0.1  # rad
#: Turning an engaged screw back this far (rad) beyond where its thread caught frees it.
BACK_OUT_TURN = 2 * np.pi
FASTEN_TOLERANCE = 0.05  # rad of slot hinge short of its limit (= 0.014 mm at 1.8 mm pitch)
#: Before it seats, a peg is *engaged* while its tip is within these of its hole's mouth (above it along the
#: axis, off the axis): a state for the info and the tests, no force or weld depends on it.
ENGAGED_AXIAL = 0.01  # m
ENGAGED_LATERAL = 1e-3  # m


class State(IntEnum):
    FREE = 0
    ENGAGED = 1
    SEATED = 2
    FASTENED = 3


#: Each state's name as the info reports it (looked up once: an enum's ``name`` is slow at every step).
STATE_NAMES = {s: s.name.lower() for s in State}


def lip_force(model: mujoco.MjModel, data: mujoco.MjData, slot: Slot, out: np.ndarray) -> float:
    """The axial force (N, along the pilot hole's axis) the screw's shank presses on its thread's lip with:
    the normal forces of the shank's contacts with the lip's pieces, projected on the slot's axis."""
    if data.ncon == 0 or slot.lip.size == 0:
        return 0.0
    geom = data.contact.geom[: data.ncon]
    hits = np.nonzero(
        ((geom[:, 0] == slot.shank) & np.isin(geom[:, 1], slot.lip))
        | ((geom[:, 1] == slot.shank) & np.isin(geom[:, 0], slot.lip))
    )[0]
    axis = data.xmat[slot.body].reshape(3, 3)[:, 2]
    total = 0.0
    for i in hits:
        mujoco.mj_contactForce(model, data, int(i), out)
        total += abs(out[0] * float(data.contact.frame[i][:3] @ axis))
    return total


def pair_error(data: mujoco.MjData, fixed_site: int, held_site: int) -> tuple[float, float, float]:
    """``(axial, lateral, angle)`` of a held attachment relative to its fixed mate.

    ``axial`` is the height of the held point above the fixed one along the fixed normal (0 when seated,
    positive before), ``lateral`` its distance from the fixed axis, ``angle`` between the held normal and
    the opposite of the fixed normal.
    """
    pf, ph = data.site_xpos[fixed_site], data.site_xpos[held_site]
    nf = data.site_xmat[fixed_site].reshape(3, 3)[:, 2]
    nh = data.site_xmat[held_site].reshape(3, 3)[:, 2]
    d = ph - pf
    axial = float(d @ nf)
    lateral = length(d - axial * nf)
    angle = float(np.arccos(clamp_scalar(-nh @ nf, -1.0, 1.0)))
    return axial, lateral, angle


class ConnectionMechanics:
    """The connection state machines of one env (see the module docstring): per operation and connection
    instance a :class:`State`, the seat counter of the current insertion and the current screw's progress.

    :meth:`reset` once per episode, :meth:`begin` per operation, then :meth:`update` after every control
    step; it creates the welds (at the pose the bodies actually have) and returns True on fastening.
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        data: mujoco.MjData,
        index: SceneIndex,
        gripper: FloatingGripper,
        operations: Sequence[Operation],
    ):
        self.model, self.data, self.index, self.gripper = model, data, index, gripper
        self.operations = tuple(operations)
        self.states: dict[int, dict[str, State]] = {}
        self.progress = self.last_progress = 0.0
        self._force6 = np.zeros(6)  # mj_contactForce's output, allocated once
        self._shank_bits = (0, 0)  # a caught screw's shank contact bits, restored if it is backed out

    def reset(self) -> None:
        self.states = {op.index: dict.fromkeys(op.instances, State.FREE) for op in self.operations}

    def fasten_as_designed(self, op: Operation, plan: OperationPlan | None, design: dict[str, Pose]) -> None:
        """Fasten an operation's connections exactly at the design's relative poses (single-operation
        episodes start with every earlier operation done); without a plan (its bodies are not in this
        scene) only its state is set."""
        for eq in plan.welds if plan is not None else ():
            b1, b2 = self.model.eq_obj1id[eq], self.model.eq_obj2id[eq]
            n1, n2 = self.model.body(b1).name, self.model.body(b2).name
            set_weld(self.model, self.data, eq, design[n1], design[n2])
        self.states[op.index] = dict.fromkeys(op.instances, State.FASTENED)

    def begin(self, plan: OperationPlan) -> None:
        """Start an operation: nothing seated, no screw progress."""
        self.seated_steps = 0
        self.last_held = self.data.xpos[self.index.bodies[plan.grasp]].copy()
        self.progress = 0.0
        self.screw_start = 0.0

    def fastened(self, op: Operation) -> bool:
        return all(s == State.FASTENED for s in self.states[op.index].values())

    def screw_engaged(self, plan: OperationPlan) -> bool:
        return plan.screw is not None and self.states[plan.op.index][plan.screw] >= State.ENGAGED

    def update(self, plan: OperationPlan, rot: float, trans: float) -> bool:
        """Advance the state machines of the current operation (``rot`` / ``trans``: the held component's
        errors against its ground truth); True when it became fastened this step."""
        self.last_progress = self.progress
        op, data, model = plan.op, self.data, self.model
        states = self.states[op.index]
        if all(s == State.FASTENED for s in states.values()):
            return False
        if plan.screw is not None:
            return self._update_screw(plan)
        errors = [pair_error(data, f, h) for f, h in plan.pairs]
        now = data.xpos[self.index.bodies[plan.grasp]].copy()
        settled = length(now - self.last_held) < SETTLED_MOTION
        self.last_held = now
        seated = (
            all(abs(a) < SEAT_AXIAL and lat < SEAT_LATERAL and ang < SEAT_ANGLE for a, lat, ang in errors)
            and trans < SEAT_TRANSLATION
            and rot < SEAT_ANGLE
            and settled
        )
        for i, (a, lat, _) in zip(op.instances, errors, strict=False):
            states[i] = (
                State.SEATED
                if seated
                else (State.ENGAGED if a < ENGAGED_AXIAL and lat < ENGAGED_LATERAL else State.FREE)
            )
        self.seated_steps = self.seated_steps + 1 if seated else 0
        if self.seated_steps < SEAT_STEPS:
            return False
        mujoco.mj_kinematics(model, data)  # mj_step left the poses one substep old: freeze the actual ones
        for eq in plan.welds:
            set_weld(model, data, eq)
        self.states[op.index] = dict.fromkeys(op.instances, State.FASTENED)
        return True

    def _update_screw(self, plan: OperationPlan) -> bool:
        idx, data, model = self.index, self.data, self.model
        screw = plan.screw
        assert screw is not None
        slot = idx.slots[screw]
        states = self.states[plan.op.index]
        if states[screw] == State.FREE:
            axial, lateral, angle = pair_error(data, *plan.pairs[0])
            if (
                axial - plan.screw_tip <= 0.0  # the tip is in the mouth
                and lateral < plan.screw_capture
                and angle < ENGAGE_ANGLE
                and lip_force(model, data, slot, self._force6) >= ENGAGE_FORCE
            ):
                self._engage(plan, max(axial, 0.0))
            return False
        theta = data.qpos[slot.hinge_qadr]
        if theta < self.screw_start - BACK_OUT_TURN:  # backed out past the thread's start
            release(data, [slot.weld])
            model.geom_contype[slot.shank], model.geom_conaffinity[slot.shank] = self._shank_bits
            states[screw] = State.FREE
            self.progress = 0.0
            return False
        self.progress = float(np.clip(1.0 - theta / self.screw_start, 0.0, 1.0)) if self.screw_start else 1.0
        if theta < -FASTEN_TOLERANCE:
            return False
        release(data, [slot.weld, idx.grasp[plan.grasp]])  # driven home: the bit leaves the head
        mujoco.mj_kinematics(model, data)
        for eq in plan.welds:
            set_weld(model, data, eq)
        states[screw] = State.FASTENED
        self.progress = 1.0
        return True

    def _engage(self, plan: OperationPlan, height: float) -> None:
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
        on_axis = slot_pose.compose(Pose(yaw(phi), np.zeros(3)))
        set_weld(model, data, slot.weld, slot_pose, on_axis)
        # The thread's catch centres the tip onto the hole axis, and the tool holding the screw coaxially
        # follows: a shift of at most the chamfer's reach (the tip was within it of the axis to engage).
        shift = on_axis.t - self.gripper.flange_pose(data).t
        shift[2] = 0.0
        norm = float(np.linalg.norm(shift))
        if norm > plan.screw_capture:
            shift *= plan.screw_capture / norm
        # the thread cuts its way: the shank touches nothing from now on (the head still does)
        self._shank_bits = (int(model.geom_contype[slot.shank]), int(model.geom_conaffinity[slot.shank]))
        model.geom_contype[slot.shank] = model.geom_conaffinity[slot.shank] = 0
        self.gripper.shift(data, shift, axes=(0, 1))
        mujoco.mj_kinematics(model, data)
        set_weld(model, data, idx.grasp[plan.grasp])
        self.screw_start = float(data.qpos[slot.hinge_qadr])
        self.states[plan.op.index][plan.screw or ""] = State.ENGAGED
