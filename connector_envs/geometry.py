"""Rigid-body geometry every layer shares: poses, rotations, feature frames and the rods connectors are
made of. Pure numpy (MuJoCo only for its quaternion conversions); it imports nothing of the project."""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np
from numpy.typing import ArrayLike, NDArray

FloatArray = NDArray[np.float64]

#: Chamfer of a pin's tip (tenon, peg, stud; dowels and screws alike): ``min(PIN_CHAMFER, fraction x
#: diameter)``. It widens the capture range of an insertion from the clearance to about the chamfer, as
#: on real dowels and tenons, and makes a tip that lands on a hole's edge slide towards its centre.
PIN_CHAMFER = 1.0e-3
PIN_CHAMFER_FRACTION = 0.2
#: Sides of the polygon that stands in for a round pin (inscribed in its circle).
PIN_SEGMENTS = 24


def length(v: NDArray[np.float64]) -> float:
    """The Euclidean length of a 1-D vector: ``numpy.linalg.norm``'s own arithmetic (the square root of
    ``v.dot(v)``) without its dispatch, so bit for bit its value at under half its cost (every step)."""
    return math.sqrt(float(v.dot(v)))


def clamp(x: ArrayLike, lo: ArrayLike, hi: ArrayLike) -> FloatArray:
    """``numpy.clip(x, lo, hi)`` (the maximum with ``lo``, then the minimum with ``hi``) without its
    dispatch: the same values, NaN kept, at a fraction of its cost on a step's small arrays."""
    return np.minimum(np.maximum(x, lo), hi)


def clamp_scalar(x: float, lo: float, hi: float) -> float:
    """:func:`clamp` of one number (a NaN stays NaN)."""
    return min(max(float(x), lo), hi)


@dataclass(frozen=True, eq=False)
class Pose:
    """A rigid transform ``x -> R x + t``.

    Attributes:
        R: (3, 3) rotation matrix.
        t: (3,) translation (m).
        cost: Value of the eq. 1 objective at the solution (0 for composed poses).
        free_axis: Unit axis, in the output frame, about which rotation is undetermined, or ``None``.
        degenerate: True when no rotation information was available at all (``R`` is then identity).
    """

    R: FloatArray
    t: FloatArray
    cost: float = 0.0
    free_axis: FloatArray | None = None
    degenerate: bool = False

    @property
    def underdetermined(self) -> bool:
        """True when the inputs did not fix the rotation completely."""
        return self.free_axis is not None or self.degenerate

    @staticmethod
    def identity() -> Pose:
        return Pose(np.eye(3), np.zeros(3))

    def apply(self, points: ArrayLike) -> FloatArray:
        """Transform (..., 3) points."""
        return np.asarray(points, dtype=float) @ self.R.T + self.t

    def rotate(self, vectors: ArrayLike) -> FloatArray:
        """Rotate (..., 3) direction vectors."""
        return np.asarray(vectors, dtype=float) @ self.R.T

    def compose(self, other: Pose) -> Pose:
        """``self ∘ other``: first ``other``, then ``self``. An undetermined axis of either is carried over
        (``self``'s first), expressed in the output frame."""
        free = self.free_axis
        if free is None and other.free_axis is not None:
            free = self.R @ other.free_axis
        return Pose(
            self.R @ other.R,
            self.R @ other.t + self.t,
            free_axis=free,
            degenerate=self.degenerate or other.degenerate,
        )

    def inverse(self) -> Pose:
        return Pose(self.R.T, -self.R.T @ self.t)

    def matrix(self) -> FloatArray:
        """The 4x4 homogeneous matrix."""
        m = np.eye(4)
        m[:3, :3], m[:3, 3] = self.R, self.t
        return m


def shortest_arc(u: ArrayLike, v: ArrayLike) -> FloatArray:
    """The rotation of least angle taking unit vector ``u`` to unit vector ``v``.

    For opposite vectors the rotation is by pi about the axis ``u x e``, with ``e`` the coordinate axis
    least aligned with ``u`` (a fixed, documented choice).
    """
    u = np.asarray(u, dtype=float) / np.linalg.norm(u)
    v = np.asarray(v, dtype=float) / np.linalg.norm(v)
    c = float(np.dot(u, v))
    if c < -1.0 + 1e-12:
        e = np.eye(3)[int(np.argmin(np.abs(u)))]
        axis = np.cross(u, e)
        axis /= np.linalg.norm(axis)
        return 2.0 * np.outer(axis, axis) - np.eye(3)
    w = np.cross(u, v)
    k = np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])
    return np.eye(3) + k + k @ k / (1.0 + c)


def geodesic_distance(R1: ArrayLike, R2: ArrayLike) -> float:
    """Angle (rad) of the rotation taking ``R1`` to ``R2``: ``arccos((tr(R1^T R2) - 1) / 2)``."""
    R1, R2 = np.asarray(R1, float), np.asarray(R2, float)
    c = (np.trace(R1.T @ R2) - 1.0) / 2.0
    return float(np.arccos(clamp_scalar(c, -1.0, 1.0)))


def rot_z(quarter_turns: int) -> FloatArray:
    """An exact rotation by ``quarter_turns`` x 90 degrees about z."""
    c, s = [(1, 0), (0, 1), (-1, 0), (0, -1)][quarter_turns % 4]
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]], dtype=float)


def yaw(angle: float) -> FloatArray:
    """The rotation by ``angle`` (rad) about z."""
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])


def quat(R: ArrayLike) -> list[float]:
    """MuJoCo's ``(w, x, y, z)`` quaternion of a rotation matrix."""
    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, np.asarray(R, dtype=float).ravel())
    return q.tolist()


def rotation_vector(R: ArrayLike) -> FloatArray:
    """Axis times angle (rad) of a rotation matrix."""
    q = np.array(quat(R))
    v = np.zeros(3)
    mujoco.mju_quat2Vel(v, q, 1.0)
    return v


def feature_frame(normal: ArrayLike) -> FloatArray:
    """Rotation whose z axis is ``normal`` (shortest arc from +z): the frame features are built in."""
    return shortest_arc([0.0, 0.0, 1.0], np.asarray(normal, dtype=float))


def chamfer(diameter: float) -> float:
    """The chamfer (m) of a pin of this diameter."""
    return min(PIN_CHAMFER, PIN_CHAMFER_FRACTION * diameter)


def rod_vertices(
    diameter: float, z0: float, z1: float, chamfer_low: bool, chamfer_high: bool, segments: int = PIN_SEGMENTS
) -> FloatArray:
    """A rod along z from ``z0`` to ``z1`` (a dowel, a screw's shank), its ends chamfered as asked."""
    r, c = diameter / 2, chamfer(diameter)
    k = np.arange(segments) * 2 * np.pi / segments
    ring = lambda rad, z: [(rad * np.cos(a), rad * np.sin(a), z) for a in k]  # noqa: E731
    pts = ring(r - c, z0) + ring(r, z0 + c) if chamfer_low else ring(r, z0)
    pts += ring(r - c, z1) + ring(r, z1 - c) if chamfer_high else ring(r, z1)
    return np.asarray(pts)
