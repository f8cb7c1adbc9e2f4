"""Welds and poses: the helpers that read a body's pose, freeze two bodies' relative pose in a weld
(anchored where it acts) and find what is welded together. The connection mechanics
(:mod:`connector_envs.mechanics`), the env's operation set-up and the validity checks share them.
"""

from __future__ import annotations

from collections.abc import Iterable

import mujoco
import numpy as np

from .geometry import Pose, clamp_scalar, geodesic_distance, length
from .model import SceneIndex

#: Weight of a weld's rotational residual against its translational one (MuJoCo's torquescale). At 1 a
#: fastened 1 g dowel turned 0.5 rad under 1 N m; 20 holds every connection and grasp of the four tasks
#: to < 10 mrad (benchmarks/connection_hold.py); 40 made one screw's lock weld chatter (50 mrad).
TORQUESCALE = 20.0


def body_pose(data: mujoco.MjData, body: int) -> Pose:
    """A body's world pose as the last kinematics left it."""
    return Pose(data.xmat[body].reshape(3, 3).copy(), data.xpos[body].copy())


def weld_anchor(model: mujoco.MjModel, eq: int) -> tuple[int, np.ndarray]:
    """Where weld ``eq`` acts: at body2's centre of mass (body id, point in its frame). The model declares
    every weld with the body it holds as body2: the connector on its part, the part in the gripper or on
    its fixture, the screw on its slot. A weld anchored at a far body's origin held a 1 g dowel through a
    0.15-0.8 m lever and let it go under 20 N; anchored at the light slot instead of the screw, a pushed
    screw slid 0.75 mm along its thread without turning."""
    b2 = int(model.eq_obj2id[eq])
    return b2, model.body_ipos[b2].copy()


def set_weld(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    eq: int,
    pose1: Pose | None = None,
    pose2: Pose | None = None,
    torquescale: float = TORQUESCALE,
) -> None:
    """Activate weld ``eq`` so that it holds body2 at the given relative pose to body1 (default: the pose
    the two bodies have now; the caller refreshes kinematics first), anchored where it acts
    (:func:`weld_anchor`)."""
    b1, b2 = model.eq_obj1id[eq], model.eq_obj2id[eq]
    p1 = pose1 or body_pose(data, b1)
    p2 = pose2 or body_pose(data, b2)
    _, local = weld_anchor(model, eq)
    anchor = p2.apply(local)  # world point
    rel = p1.inverse().compose(p2)
    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, rel.R.ravel())
    row = model.eq_data[eq]
    row[:] = 0.0
    row[0:3] = p2.inverse().apply(anchor)  # the anchor in body2's frame
    row[3:6] = p1.inverse().apply(anchor)  # the same point in body1's frame
    row[6:10] = q
    row[10] = torquescale
    data.eq_active[eq] = 1


def release(data: mujoco.MjData, eqs: np.ndarray | list[int]) -> None:
    """Deactivate welds."""
    data.eq_active[np.asarray(eqs, dtype=int)] = 0


def pose_error(actual: Pose, truth: Pose, axisymmetric: bool = False) -> tuple[float, float]:
    """``(rotation rad, translation m)`` of a pose against the truth; for axisymmetric bodies (dowels,
    screws) the spin about their axis does not count."""
    trans = length(actual.t - truth.t)
    if axisymmetric:
        rot = float(np.arccos(clamp_scalar(actual.R[:, 2] @ truth.R[:, 2], -1.0, 1.0)))
    else:
        rot = geodesic_distance(actual.R, truth.R)
    return rot, trans


def welded_groups(index: SceneIndex, data: mujoco.MjData, bodies: Iterable[str]) -> list[list[str]]:
    """Groups of ``bodies`` held together by active connection welds (each sorted, in order of their
    first body)."""
    active = [p for p, eq in index.pair_weld.items() if data.eq_active[eq]]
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
