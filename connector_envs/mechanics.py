"""Connection mechanics: per connection instance ``free -> engaged -> seated -> fastened``.

* Mortise-tenon and dowel: *seated* when every held attachment is within :data:`SEAT_AXIAL` of full
  depth, :data:`SEAT_LATERAL` of the hole axis and :data:`SEAT_ANGLE` of the axis direction, the held
  component within :data:`SEAT_TRANSLATION` / :data:`SEAT_ANGLE` of its pose relative to the fixed one,
  and it has stopped moving (:data:`SETTLED_MOTION`), for :data:`SEAT_STEPS` consecutive control steps;
  then a weld freezes the pose the two bodies actually have (nothing is moved): *fastened*.
* Screw: *engaged* when its tip reaches the pilot hole's mouth on axis (:data:`ENGAGE_LATERAL`,
  :data:`ENGAGE_ANGLE`): the screw is welded to its slot, whose hinge and slide are coupled by the pitch,
  so it can only turn about the hole axis and advances only as it turns (the thread catching centres the
  tip onto the axis: at most :data:`ENGAGE_LATERAL`). It is *fastened* when the slot hinge reaches its
  limit (head down, within :data:`FASTEN_TOLERANCE`): lock welds join it to both parts.

The trigger thresholds are looser than or equal to the success thresholds, and both errors are reported.
"""

from __future__ import annotations

from enum import IntEnum

import mujoco
import numpy as np

from .alignment import Pose, geodesic_distance

SEAT_AXIAL = 0.5e-3  # m
SEAT_LATERAL = 0.5e-3  # m
SEAT_ANGLE = 0.05  # rad
SEAT_STEPS = 3
SEAT_TRANSLATION = 0.5e-3  # m, held component against its pose relative to the fixed one
SETTLED_MOTION = 0.05e-3  # m per control step: the held component has stopped moving
ENGAGE_AXIAL = 0.5e-3  # m, tip above the pilot mouth
ENGAGE_LATERAL = 0.5e-3  # m
ENGAGE_ANGLE = 0.1  # rad
FASTEN_TOLERANCE = 0.05  # rad of slot hinge short of its limit (= 0.014 mm at 1.8 mm pitch)
#: Success of an operation (Section V-C): held component within these of its ground-truth pose.
SUCCESS_ROTATION = 0.05  # rad
SUCCESS_TRANSLATION = 0.2e-3  # m


class State(IntEnum):
    FREE = 0
    ENGAGED = 1
    SEATED = 2
    FASTENED = 3


def site_pose(data: mujoco.MjData, site: int) -> Pose:
    return Pose(data.site_xmat[site].reshape(3, 3).copy(), data.site_xpos[site].copy())


def body_pose(data: mujoco.MjData, body: int) -> Pose:
    return Pose(data.xmat[body].reshape(3, 3).copy(), data.xpos[body].copy())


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
    lateral = float(np.linalg.norm(d - axial * nf))
    angle = float(np.arccos(np.clip(-nh @ nf, -1.0, 1.0)))
    return axial, lateral, angle


def set_weld(
    model: mujoco.MjModel, data: mujoco.MjData, eq: int, pose1: Pose | None = None, pose2: Pose | None = None
) -> None:
    """Activate weld ``eq`` so that it holds body2 at the given relative pose to body1 (default: the pose
    the two bodies have now)."""
    b1, b2 = model.eq_obj1id[eq], model.eq_obj2id[eq]
    p1 = pose1 or body_pose(data, b1)
    p2 = pose2 or body_pose(data, b2)
    rel = p1.inverse().compose(p2)
    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, rel.R.ravel())
    row = model.eq_data[eq]
    row[:] = 0.0
    row[3:6] = rel.t  # body2's origin in body1's frame
    row[6:10] = q
    row[10] = 1.0  # torquescale
    data.eq_active[eq] = 1


def release(data: mujoco.MjData, eqs: np.ndarray | list[int]) -> None:
    data.eq_active[np.asarray(eqs, dtype=int)] = 0


def pose_error(actual: Pose, truth: Pose, axisymmetric: bool = False) -> tuple[float, float]:
    """``(rotation rad, translation m)`` of a pose against the truth; for axisymmetric bodies (dowels,
    screws) the spin about their axis does not count."""
    trans = float(np.linalg.norm(actual.t - truth.t))
    if axisymmetric:
        rot = float(np.arccos(np.clip(actual.R[:, 2] @ truth.R[:, 2], -1.0, 1.0)))
    else:
        rot = geodesic_distance(actual.R, truth.R)
    return rot, trans
