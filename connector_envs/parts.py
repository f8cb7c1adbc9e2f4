"""Procedural parts: axis-aligned boxes with connector features, and the exact collision geometry of each.

A part is a union of axis-aligned boxes in its own frame plus *features* on box faces: holes cut into the
body (``hole``, ``screw_hole``, ``mortise``, ``socket``) and protrusions standing out of it (``peg``,
``tenon``, ``stud``). Features are the attachment points of the assembly graph, so the geometry and the
annotations come from the same numbers.

Collision geometry keeps every feature open and exact (CoACD would fill small holes: docs/byo.md):

* Around each round hole an *exclusion zone* (a rectangular prism from the face to the hole's depth) is
  filled by ``HOLE_SEGMENTS`` convex sector prisms whose inner faces form a polygon circumscribing the hole
  circle, so the hole is never narrower than its nominal diameter anywhere.
* A square hole (mortise) is its own exclusion zone: the surrounding boxes are its walls.
* The rest of each body box is split on the grid of zone boundaries into solid cells, merged greedily into
  as few boxes as the greedy pass finds.
* Protrusions are convex prisms with a chamfered tip (:func:`pin_vertices`).

Every piece is convex; MuJoCo collides boxes and cylinders natively and the rest as convex meshes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from .errors import ConnectorEnvsError
from .geometry import PIN_SEGMENTS, chamfer, feature_frame
from .graph import Attachment

#: Sides of the polygon that stands in for a round hole in the collision geometry.
HOLE_SEGMENTS = 16
#: Segments of round features in the visual meshes.
VISUAL_SEGMENTS = 32
#: Kinds cut into the part (the others, peg, tenon and stud, stand out of it).
HOLE_KINDS = frozenset({"hole", "screw_hole", "mortise", "socket"})
#: Square cross-section kinds (``diameter`` is then the side length).
SQUARE_KINDS = frozenset({"mortise", "tenon"})
#: Exclusion zone half-width as a multiple of the hole polygon's circumradius.
ZONE_FACTOR = 1.35

Vec3 = tuple[float, float, float]


class PartGeometryError(ConnectorEnvsError, ValueError):
    """A part's features do not fit its body (off a face, overlapping, too deep)."""


@dataclass(frozen=True)
class Box:
    """An axis-aligned box in the part frame, by centre and full extents (m)."""

    center: Vec3
    size: Vec3

    @property
    def lo(self) -> NDArray[np.float64]:
        return np.asarray(self.center) - np.asarray(self.size) / 2

    @property
    def hi(self) -> NDArray[np.float64]:
        return np.asarray(self.center) + np.asarray(self.size) / 2


@dataclass(frozen=True)
class RoundBody:
    """A solid cylinder body along a part axis (0, 1, 2): centre, radius and full length (m). Features sit
    on its end faces; holes in it must be on its axis."""

    center: Vec3
    axis: int
    radius: float
    length: float

    @property
    def lo(self) -> NDArray[np.float64]:
        half = np.full(3, self.radius)
        half[self.axis] = self.length / 2
        return np.asarray(self.center) - half

    @property
    def hi(self) -> NDArray[np.float64]:
        half = np.full(3, self.radius)
        half[self.axis] = self.length / 2
        return np.asarray(self.center) + half

    @property
    def size(self) -> tuple[float, float, float]:
        s = [2 * self.radius] * 3
        s[self.axis] = self.length
        return (s[0], s[1], s[2])


Body = Box | RoundBody


@dataclass(frozen=True)
class ConvexPiece:
    """A convex collision piece given by its vertices (part frame)."""

    vertices: tuple[Vec3, ...]


@dataclass(frozen=True)
class Cylinder:
    """A cylinder collision piece: centre, unit axis, radius and half-length."""

    center: Vec3
    axis: Vec3
    radius: float
    half_length: float


@dataclass
class PartGeometry:
    """Body boxes and features of one part; :meth:`collision` and :meth:`visual_mesh` derive the rest."""

    boxes: list[Body]
    features: list[Attachment] = field(default_factory=list)

    # ---- features ----------------------------------------------------------------------------------
    def add(self, feature: Attachment) -> Attachment:
        axis, sign = _axis_of(feature.normal)
        if feature.diameter is None or feature.depth is None:
            raise PartGeometryError(f"feature {feature.id!r} needs a diameter and a depth")
        self._host(feature, axis, sign)  # raises if it is not on a face
        if any(f.id == feature.id for f in self.features):
            raise PartGeometryError(f"duplicate feature id {feature.id!r}")
        self.features.append(feature)
        return feature

    def sorted_features(self) -> list[Attachment]:
        """Features by id: identical parts give identical files whatever order they were declared in."""
        return sorted(self.features, key=lambda f: f.id)

    def _host(self, f: Attachment, axis: int, sign: int) -> int:
        """Index of the body box whose face (normal ``sign * e_axis``) carries the feature."""
        p = np.asarray(f.position)
        for i, b in enumerate(self.boxes):
            face = b.hi[axis] if sign > 0 else b.lo[axis]
            others = [k for k in range(3) if k != axis]
            if abs(p[axis] - face) > 1e-9:
                continue
            if isinstance(b, RoundBody):
                if b.axis == axis and np.hypot(*(p[k] - b.center[k] for k in others)) <= b.radius + 1e-9:
                    return i
            elif all(b.lo[k] - 1e-9 <= p[k] <= b.hi[k] + 1e-9 for k in others):
                return i
        raise PartGeometryError(
            f"feature {f.id!r} at {f.position} is not on a box face with normal {f.normal}"
        )

    def extent(self, position: Vec3, normal: Vec3) -> float:
        """Thickness of the body behind a face point, along ``-normal`` (for through holes)."""
        axis, sign = _axis_of(normal)
        b = self.boxes[self._host(Attachment("_", "hole", position, normal, 1.0, 1.0), axis, sign)]
        return float(b.size[axis])

    # ---- collision ---------------------------------------------------------------------------------
    def collision(self) -> tuple[list[Box], list[ConvexPiece], list[Cylinder]]:
        """Convex collision pieces: boxes (body cells), convex meshes (sector prisms around round holes,
        chamfered pins), cylinders (round bodies)."""
        boxes: list[Box] = []
        sectors: list[ConvexPiece] = []
        cylinders: list[Cylinder] = []
        zones_by_box: dict[int, list[tuple[NDArray[np.float64], NDArray[np.float64]]]] = {}
        for f in self.sorted_features():
            axis, sign = _axis_of(f.normal)
            host = self._host(f, axis, sign)
            b = self.boxes[host]
            assert f.diameter is not None and f.depth is not None
            if f.kind in HOLE_KINDS:
                if f.depth > b.size[axis] + 1e-9:
                    raise PartGeometryError(
                        f"hole {f.id!r} is {f.depth} deep but the body is {b.size[axis]} thick"
                    )
                if isinstance(b, RoundBody):
                    zones_by_box.setdefault(host, []).append(_round_zone(f, b, axis, sign))
                    sectors += _annular_prisms(f, b, *zones_by_box[host][-1], axis)
                    continue
                lo, hi = _zone(f, b, axis, sign)
                zones_by_box.setdefault(host, []).append((lo, hi))
                if f.kind not in SQUARE_KINDS:
                    sectors += _sector_prisms(f, lo, hi, axis, sign)
            else:
                sectors.append(ConvexPiece(tuple(map(tuple, pin_vertices(f).tolist()))))
        for i, b in enumerate(self.boxes):
            zones = zones_by_box.get(i, [])
            _check_disjoint(zones, i)
            if isinstance(b, RoundBody):
                cylinders += _round_remainder(b, zones)
            else:
                boxes += _solid_cells(b, zones)
        return boxes, sectors, cylinders

    # ---- visual ------------------------------------------------------------------------------------
    def visual_mesh(self):  # -> trimesh.Trimesh
        """The watertight visual mesh with real holes and protrusions (manifold3d booleans)."""
        import manifold3d as mf
        import trimesh

        solids = []
        for b in self.boxes:
            if isinstance(b, RoundBody):
                solids.append(_cylinder_solid(b.radius, b.length, b.axis, np.asarray(b.center)))
            else:
                solids.append(mf.Manifold.cube(list(b.size), True).translate(list(b.center)))
        body = mf.Manifold.batch_boolean(solids, mf.OpType.Add)
        cuts, adds = [], []
        for f in self.sorted_features():
            axis, _ = _axis_of(f.normal)
            assert f.diameter is not None and f.depth is not None
            eps = 1e-4  # cut slightly beyond the face so that no sliver remains
            if f.kind in HOLE_KINDS:
                length = f.depth + eps
                center = np.asarray(f.position) - np.asarray(f.normal) * (f.depth - eps) / 2
                cuts.append(_solid(f, axis, length, center))
            else:
                import manifold3d as mf

                inside = np.asarray(f.position) - np.asarray(f.normal) * eps  # overlap the body a little
                adds.append(
                    mf.Manifold.hull_points((pin_vertices(f, VISUAL_SEGMENTS) + inside - f.position).tolist())
                )
        if cuts:
            body = body - mf.Manifold.batch_boolean(cuts, mf.OpType.Add)
        if adds:
            body = body + mf.Manifold.batch_boolean(adds, mf.OpType.Add)
        mesh = body.to_mesh()
        return trimesh.Trimesh(
            np.asarray(mesh.vert_properties)[:, :3], np.asarray(mesh.tri_verts), process=True
        )


def _solid(f: Attachment, axis: int, length: float, center: NDArray[np.float64]):  # -> manifold3d.Manifold
    import manifold3d as mf

    assert f.diameter is not None
    if f.kind in SQUARE_KINDS:
        size = [f.diameter] * 3
        size[axis] = length
        return mf.Manifold.cube(size, True).translate(list(center))
    return _cylinder_solid(f.diameter / 2, length, axis, center)


def _cylinder_solid(radius: float, length: float, axis: int, center: NDArray[np.float64]):  # -> Manifold
    import manifold3d as mf

    cyl = mf.Manifold.cylinder(length, radius, radius, VISUAL_SEGMENTS, True)
    if axis == 0:
        cyl = cyl.rotate([0.0, 90.0, 0.0])
    elif axis == 1:
        cyl = cyl.rotate([90.0, 0.0, 0.0])
    return cyl.translate(list(center))


def _axis_of(normal: Vec3) -> tuple[int, int]:
    n = np.asarray(normal, dtype=float)
    axis = int(np.argmax(np.abs(n)))
    if abs(abs(n[axis]) - 1.0) > 1e-9 or np.sum(np.abs(n)) - abs(n[axis]) > 1e-9:
        raise PartGeometryError(f"feature normals must be along a box axis, got {normal}")
    return axis, int(np.sign(n[axis]))


def _zone(f: Attachment, b: Box, axis: int, sign: int) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The exclusion prism of a hole: around it in the face plane, from the face to the hole's depth."""
    assert f.diameter is not None and f.depth is not None
    p = np.asarray(f.position, dtype=float)
    r = f.diameter / 2
    half = r if f.kind in SQUARE_KINDS else ZONE_FACTOR * r / math.cos(math.pi / HOLE_SEGMENTS)
    lo, hi = p - half, p + half
    lo, hi = np.maximum(lo, b.lo), np.minimum(hi, b.hi)
    if f.kind not in SQUARE_KINDS:
        circum = r / math.cos(math.pi / HOLE_SEGMENTS)
        for k in range(3):
            if k != axis and (p[k] - lo[k] < circum + 1e-4 or hi[k] - p[k] < circum + 1e-4):
                raise PartGeometryError(f"hole {f.id!r} is too close to the edge of its box to keep a wall")
    elif any(lo[k] > p[k] - r + 1e-9 or hi[k] < p[k] + r - 1e-9 for k in range(3) if k != axis):
        raise PartGeometryError(f"mortise {f.id!r} runs off the edge of its box")
    if sign > 0:
        lo[axis], hi[axis] = p[axis] - f.depth, p[axis]
    else:
        lo[axis], hi[axis] = p[axis], p[axis] + f.depth
    lo[axis], hi[axis] = max(lo[axis], b.lo[axis]), min(hi[axis], b.hi[axis])
    return lo, hi


def _round_zone(
    f: Attachment, b: RoundBody, axis: int, sign: int
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Axial extent of a hole in a round body (the hole must be on the body's axis)."""
    assert f.diameter is not None and f.depth is not None
    p = np.asarray(f.position, dtype=float)
    if any(abs(p[k] - b.center[k]) > 1e-9 for k in range(3) if k != axis):
        raise PartGeometryError(f"hole {f.id!r} in a round body must be on its axis")
    circum = (f.diameter / 2) / math.cos(math.pi / HOLE_SEGMENTS)
    if circum > b.radius * math.cos(math.pi / HOLE_SEGMENTS) - 1e-4:
        raise PartGeometryError(f"hole {f.id!r} leaves no wall in its round body")
    lo, hi = b.lo.copy(), b.hi.copy()
    if sign > 0:
        lo[axis] = p[axis] - f.depth
    else:
        hi[axis] = p[axis] + f.depth
    return lo, hi


def _annular_prisms(
    f: Attachment, b: RoundBody, lo: NDArray[np.float64], hi: NDArray[np.float64], axis: int
) -> list[ConvexPiece]:
    """Convex prisms between the hole polygon (circumscribing the hole) and the body polygon (inscribed in
    the body circle)."""
    assert f.diameter is not None
    u, v = [k for k in range(3) if k != axis]
    inner = (f.diameter / 2) / math.cos(math.pi / HOLE_SEGMENTS)
    outer = b.radius
    pieces = []
    for k in range(HOLE_SEGMENTS):
        ring = []
        for t in (2 * math.pi * k / HOLE_SEGMENTS, 2 * math.pi * (k + 1) / HOLE_SEGMENTS):
            ring += [(inner * math.cos(t), inner * math.sin(t)), (outer * math.cos(t), outer * math.sin(t))]
        verts = []
        for h in (lo[axis], hi[axis]):
            for du, dv in ring:
                x = np.empty(3)
                x[axis], x[u], x[v] = h, b.center[u] + du, b.center[v] + dv
                verts.append(tuple(float(a) for a in x))
        pieces.append(ConvexPiece(tuple(verts)))
    return pieces


def _round_remainder(
    b: RoundBody, zones: list[tuple[NDArray[np.float64], NDArray[np.float64]]]
) -> list[Cylinder]:
    """The solid part of a round body outside its holes' axial extents, as one cylinder (or none)."""
    lo, hi = float(b.lo[b.axis]), float(b.hi[b.axis])
    for zlo, zhi in zones:
        if zlo[b.axis] <= lo + 1e-9:
            lo = max(lo, float(zhi[b.axis]))
        if zhi[b.axis] >= hi - 1e-9:
            hi = min(hi, float(zlo[b.axis]))
    if hi - lo <= 1e-9:
        return []
    c = np.asarray(b.center, dtype=float).copy()
    c[b.axis] = (lo + hi) / 2
    ax = np.zeros(3)
    ax[b.axis] = 1.0
    return [Cylinder(tuple(c), tuple(ax), b.radius, (hi - lo) / 2)]


def _check_disjoint(zones: list[tuple[NDArray[np.float64], NDArray[np.float64]]], box: int) -> None:
    for i in range(len(zones)):
        for j in range(i + 1, len(zones)):
            (a0, a1), (b0, b1) = zones[i], zones[j]
            if np.all(a0 < b1 - 1e-9) and np.all(b0 < a1 - 1e-9):
                raise PartGeometryError(
                    f"two holes in body box {box} are too close: their wall zones overlap"
                )


def _sector_prisms(
    f: Attachment, lo: NDArray[np.float64], hi: NDArray[np.float64], axis: int, sign: int
) -> list[ConvexPiece]:
    """``HOLE_SEGMENTS`` convex prisms filling the zone around a round hole, inner faces tangent to it."""
    assert f.diameter is not None
    u, v = [k for k in range(3) if k != axis]
    c = np.asarray(f.position, dtype=float)
    circum = (f.diameter / 2) / math.cos(math.pi / HOLE_SEGMENTS)
    rect_lo, rect_hi = np.array([lo[u] - c[u], lo[v] - c[v]]), np.array([hi[u] - c[u], hi[v] - c[v]])
    corners = [np.array([x, y]) for x in (rect_lo[0], rect_hi[0]) for y in (rect_lo[1], rect_hi[1])]
    pieces = []
    for k in range(HOLE_SEGMENTS):
        t0, t1 = 2 * math.pi * k / HOLE_SEGMENTS, 2 * math.pi * (k + 1) / HOLE_SEGMENTS
        d0, d1 = np.array([math.cos(t0), math.sin(t0)]), np.array([math.cos(t1), math.sin(t1)])
        pts = [circum * d0, circum * d1, _ray_exit(d1, rect_lo, rect_hi), _ray_exit(d0, rect_lo, rect_hi)]
        pts += [q for q in corners if _in_wedge(q, t0, t1)]
        poly = sorted(pts, key=lambda q: (math.atan2(q[1], q[0]) - t0) % (2 * math.pi))
        verts = []
        for h in (lo[axis], hi[axis]):
            for q in poly:
                x = np.empty(3)
                x[axis], x[u], x[v] = h, c[u] + q[0], c[v] + q[1]
                verts.append(tuple(float(a) for a in x))
        pieces.append(ConvexPiece(tuple(verts)))
    return pieces


def _ray_exit(
    d: NDArray[np.float64], lo: NDArray[np.float64], hi: NDArray[np.float64]
) -> NDArray[np.float64]:
    ts = [(hi[i] if d[i] > 0 else lo[i]) / d[i] for i in range(2) if abs(d[i]) > 1e-12]
    return d * min(ts)


def _in_wedge(q: NDArray[np.float64], t0: float, t1: float) -> bool:
    a = math.atan2(q[1], q[0]) % (2 * math.pi)
    return t0 + 1e-12 < a < t1 - 1e-12


def _solid_cells(b: Box, zones: list[tuple[NDArray[np.float64], NDArray[np.float64]]]) -> list[Box]:
    """The box minus the zones, as axis-aligned boxes (grid cells merged greedily along x, y, then z)."""
    if not zones:
        return [b]
    coords = []
    for k in range(3):
        vals = {float(b.lo[k]), float(b.hi[k])}
        for lo, hi in zones:
            vals |= {float(lo[k]), float(hi[k])}
        coords.append(sorted(_dedupe(vals)))
    shape = tuple(len(c) - 1 for c in coords)
    solid = np.ones(shape, dtype=bool)
    centers = [np.array([(c[i] + c[i + 1]) / 2 for i in range(len(c) - 1)]) for c in coords]
    for lo, hi in zones:
        inside = [(centers[k] > lo[k]) & (centers[k] < hi[k]) for k in range(3)]
        solid &= ~(inside[0][:, None, None] & inside[1][None, :, None] & inside[2][None, None, :])
    used = np.zeros(shape, dtype=bool)
    out = []
    for i, j, k in zip(*np.nonzero(solid), strict=True):
        if used[i, j, k]:
            continue
        i1 = i
        while i1 + 1 < shape[0] and solid[i1 + 1, j, k] and not used[i1 + 1, j, k]:
            i1 += 1
        j1 = j
        while j1 + 1 < shape[1] and np.all(solid[i : i1 + 1, j1 + 1, k] & ~used[i : i1 + 1, j1 + 1, k]):
            j1 += 1
        k1 = k
        while k1 + 1 < shape[2] and np.all(
            solid[i : i1 + 1, j : j1 + 1, k1 + 1] & ~used[i : i1 + 1, j : j1 + 1, k1 + 1]
        ):
            k1 += 1
        used[i : i1 + 1, j : j1 + 1, k : k1 + 1] = True
        lo = np.array([coords[0][i], coords[1][j], coords[2][k]])
        hi = np.array([coords[0][i1 + 1], coords[1][j1 + 1], coords[2][k1 + 1]])
        out.append(Box(tuple((lo + hi) / 2), tuple(hi - lo)))
    return out


def _dedupe(vals: set[float], tol: float = 1e-9) -> list[float]:
    out: list[float] = []
    for v in sorted(vals):
        if not out or v - out[-1] > tol:
            out.append(v)
    return out


def pin_vertices(f: Attachment, segments: int = PIN_SEGMENTS) -> NDArray[np.float64]:
    """Vertices (part frame) of a protrusion with a chamfered tip: full section from the shoulder to
    ``depth - c``, ``c`` smaller at the tip. Round pins are polygons inscribed in their circle, so no pin is
    wider than its nominal size anywhere."""
    assert f.diameter is not None and f.depth is not None
    c = chamfer(f.diameter)
    R = feature_frame(f.normal)
    r = f.diameter / 2
    if f.kind in SQUARE_KINDS:
        ring = lambda rad: [(x, y) for x in (-rad, rad) for y in (-rad, rad)]  # noqa: E731
    else:
        k = np.arange(segments) * 2 * np.pi / segments
        ring = lambda rad: list(zip(rad * np.cos(k), rad * np.sin(k), strict=True))  # noqa: E731
    local = [(x, y, 0.0) for x, y in ring(r)] + [(x, y, f.depth - c) for x, y in ring(r)]
    local += [(x, y, f.depth) for x, y in ring(r - c)]
    return np.asarray(local) @ R.T + np.asarray(f.position)


def hole_wall(
    f: Attachment, half_width: float
) -> tuple[list[ConvexPiece], NDArray[np.float64], NDArray[np.float64]]:
    """Analytic wall of a round hole of any orientation, for meshes that are not made of boxes.

    Returns the ``HOLE_SEGMENTS`` sector prisms (part frame) filling a square prism of ``half_width``
    around the hole from its mouth to its depth, and that prism's 8 corners and the rotation used, so the
    caller can cut the prism out of the mesh it decomposes otherwise.
    """
    assert f.diameter is not None and f.depth is not None
    R = feature_frame(f.normal)
    p = np.asarray(f.position, dtype=float)
    local = Attachment(f.id, f.kind, (0.0, 0.0, 0.0), (0.0, 0.0, 1.0), f.diameter, f.depth)
    lo, hi = np.array([-half_width, -half_width, -f.depth]), np.array([half_width, half_width, 0.0])
    pieces = [
        ConvexPiece(tuple(tuple(float(a) for a in R @ np.asarray(v) + p) for v in piece.vertices))
        for piece in _sector_prisms(local, lo, hi, axis=2, sign=1)
    ]
    corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])
    return pieces, corners @ R.T + p, R
