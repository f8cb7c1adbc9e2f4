"""Pose alignment by connection matching (Manual2Skill++ Section III-C, eq. 1) and the Table 3 metrics.

Eq. 1 is solved exactly in closed form::

    min_{R in SO(3), t}  sum_i |R xa_i + t - xb_i|^2 + alpha |R na_i + nb_i|^2

The normal terms do not involve ``t``, so ``t = mean(xb) - R mean(xa)``; substituting leaves a weighted
orthogonal Procrustes problem ``max_R tr(R H)`` with ``H = sum_i pa_i pb_i^T + alpha sum_i na_i (-nb_i)^T``
(``pa``, ``pb`` centred positions), solved by the SVD ``H = U S V^T``, ``R = V diag(1, 1, det(V U^T)) U^T``.

When ``H`` has rank <= 1 (one connection instance, or all positions collinear with the normals along that
line) the rotation about one axis is not determined. The *canonical* answer is then the shortest-arc
rotation taking ``H``'s input direction to its output direction (for a single attachment: the least
rotation that makes the normals opposite); :attr:`Pose.free_axis` names the undetermined axis.
"""

from __future__ import annotations

import heapq
from collections import defaultdict
from collections.abc import Callable, Mapping, Sequence
from dataclasses import replace
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike
from scipy.spatial import cKDTree

from .geometry import FloatArray, Pose, geodesic_distance, shortest_arc
from .graph import AssemblyGraph, AttachmentRef

#: Singular-value ratio below which H counts as rank-deficient.
RANK_TOLERANCE = 1e-9
#: Part accuracy threshold on the Chamfer distance (m), as in Table 3.
PART_ACCURACY_THRESHOLD = 0.01


def _as_points(x: ArrayLike, name: str) -> FloatArray:
    arr = np.asarray(x, dtype=float)
    if arr.ndim == 1:
        arr = arr[None, :]
    if arr.ndim != 2 or arr.shape[1] != 3:
        raise ValueError(f"{name} must have shape (k, 3), got {np.shape(x)}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} contains NaN or inf")
    return arr


def objective(
    R: ArrayLike, t: ArrayLike, xa: ArrayLike, na: ArrayLike, xb: ArrayLike, nb: ArrayLike, alpha: float = 1.0
) -> float:
    """The eq. 1 objective for a given ``(R, t)``."""
    R, t = np.asarray(R, float), np.asarray(t, float)
    xa, na, xb, nb = (np.atleast_2d(np.asarray(v, float)) for v in (xa, na, xb, nb))
    pos = xa @ R.T + t - xb
    nrm = na @ R.T + nb
    return float(np.sum(pos * pos) + alpha * np.sum(nrm * nrm))


def align(xa: ArrayLike, na: ArrayLike, xb: ArrayLike, nb: ArrayLike, alpha: float = 1.0) -> Pose:
    """Solve eq. 1: the pose taking part ``a``'s attachment points onto part ``b``'s.

    Args:
        xa: (k, 3) attachment positions on ``a`` (its frame).
        na: (k, 3) unit attachment normals on ``a``.
        xb: (k, 3) matching positions on ``b``.
        nb: (k, 3) matching normals on ``b`` (mated normals end up opposite).
        alpha: Weight of the normal term (>= 0).

    Returns:
        The :class:`Pose` ``(R, t)`` with ``R xa + t ≈ xb``; ``free_axis`` is set when the rotation about
        one axis is undetermined (always for k = 1) and ``degenerate`` when the rotation is not
        constrained at all (e.g. k = 1 with ``alpha = 0``).

    Raises:
        ValueError: on wrong shapes, mismatched counts, NaN / inf, or a negative ``alpha``.
    """
    xa, na, xb, nb = (_as_points(v, n) for v, n in ((xa, "xa"), (na, "na"), (xb, "xb"), (nb, "nb")))
    k = len(xa)
    if not (len(na) == len(xb) == len(nb) == k):
        raise ValueError(
            f"xa, na, xb, nb need the same number of rows, got {k}, {len(na)}, {len(xb)}, {len(nb)}"
        )
    if not (np.isfinite(alpha) and alpha >= 0):
        raise ValueError(f"alpha must be a finite number >= 0, got {alpha}")
    ca, cb = xa.mean(axis=0), xb.mean(axis=0)
    H = (xa - ca).T @ (xb - cb) - alpha * na.T @ nb
    U, S, Vt = np.linalg.svd(H)
    # What H would be worth if every term pulled the same way: the yardstick for "numerically zero".
    data_scale = float(np.sum((xa - ca) ** 2) + np.sum((xb - cb) ** 2)) / 2.0 + alpha * k
    free_axis: FloatArray | None = None
    degenerate = False
    if S[0] <= 1e-12 * data_scale:
        R = np.eye(3)
        degenerate = True
    elif S[1] <= RANK_TOLERANCE * S[0]:
        u, v = U[:, 0], Vt[0]
        R = shortest_arc(u, v)
        free_axis = v / np.linalg.norm(v)
    else:
        d = np.sign(np.linalg.det(Vt.T @ U.T)) or 1.0
        R = Vt.T @ np.diag([1.0, 1.0, d]) @ U.T
    t = cb - R @ ca
    return Pose(R, t, cost=objective(R, t, xa, na, xb, nb, alpha), free_axis=free_axis, degenerate=degenerate)


# ---- metrics (Table 3) -------------------------------------------------------------------------------


def translation_rmse(t_pred: ArrayLike, t_true: ArrayLike) -> float:
    """Root mean squared Euclidean error of (n, 3) translations (m)."""
    d = np.atleast_2d(np.asarray(t_pred, float)) - np.atleast_2d(np.asarray(t_true, float))
    return float(np.sqrt(np.mean(np.sum(d * d, axis=1))))


def chamfer_distance(a: ArrayLike, b: ArrayLike) -> float:
    """Symmetric Chamfer distance (m): mean nearest-neighbour distance a->b plus b->a (not squared)."""
    a, b = _as_points(a, "a"), _as_points(b, "b")
    da, _ = cKDTree(b).query(a)
    db, _ = cKDTree(a).query(b)
    return float(np.mean(da) + np.mean(db))


class PoseMetrics(NamedTuple):
    """Table 3 metrics averaged over parts: GD (rad), RMSE (m), CD (m), PA (share of parts)."""

    gd: float
    rmse: float
    cd: float
    pa: float


def pose_metrics(
    pred: Mapping[str, Pose],
    true: Mapping[str, Pose],
    clouds: Mapping[str, ArrayLike],
    threshold: float = PART_ACCURACY_THRESHOLD,
) -> PoseMetrics:
    """GD / RMSE / CD / PA of predicted part poses against the true ones.

    Args:
        pred: Predicted pose per part id.
        true: Ground-truth pose per part id (same keys).
        clouds: Point cloud per part in its own frame; CD compares it transformed by both poses.
        threshold: Part accuracy counts parts with CD below this (m).
    """
    if set(pred) != set(true):
        raise ValueError(f"pred and true must have the same parts; differ in {sorted(set(pred) ^ set(true))}")
    ids = sorted(true)
    gd = [geodesic_distance(pred[p].R, true[p].R) for p in ids]
    rmse = translation_rmse([pred[p].t for p in ids], [true[p].t for p in ids])
    cd = [chamfer_distance(pred[p].apply(clouds[p]), true[p].apply(clouds[p])) for p in ids]
    return PoseMetrics(float(np.mean(gd)), rmse, float(np.mean(cd)), float(np.mean(np.array(cd) < threshold)))


# ---- whole graphs ------------------------------------------------------------------------------------


def align_graph(
    graph: AssemblyGraph,
    alpha: float = 1.0,
    attachment_noise: Mapping[tuple[str, str], tuple[ArrayLike, ArrayLike]] | None = None,
) -> dict[str, Pose]:
    """The assembled pose of every part, in the frame of the root's first leaf, from eq. 1 alone.

    Sub-assemblies are aligned bottom-up: a node's frame is its first child's frame (so, in the end, its
    first leaf's), and its other children are placed along a spanning tree of its connection edges (always
    the first edge, in the graph's order, from a placed child to an unplaced one), each edge solved with all
    its instances at once. A pose placed through an under-determined edge keeps ``free_axis`` set (in the
    root frame), so callers can see where the canonical choice was used.

    Iterative and near-linear (n log n) in the graph's size at any allowed depth: the parts form a weighted union-find
    whose representative is a sub-assembly's first leaf (its frame); placing a child links its
    representative to the node's with the placed pose, and a part's pose in its current frame is found by
    composing up that chain, with path compression.

    Args:
        graph: A validated assembly graph.
        alpha: Normal weight of eq. 1.
        attachment_noise: Optional ``(part, point) -> (position, normal)`` overrides, used to study how
            attachment annotation errors propagate (the benchmark's noise sweep).
    """
    noise = dict(attachment_noise or {})

    def attach(ref: AttachmentRef) -> tuple[ArrayLike, ArrayLike]:
        return noise.get((ref.part, ref.point)) or graph.attachment(ref)

    # edges indexed once by the node whose children they join, instead of every node scanning every connection
    parent_of = {k: n for n, kids in graph.children.items() for k in kids}
    edges_of: dict[str, list[Any]] = defaultdict(list)
    for e in graph.connections:
        a, b = e.nodes
        if a in parent_of and parent_of.get(b) == parent_of[a]:
            edges_of[parent_of[a]].append(e)
    leaves, post_order, stack = [], [], [(graph.root, False)]
    while stack:  # leaves in the graph's order; every child before its parent
        node, expanded = stack.pop()
        kids = graph.children.get(node, ())
        if not kids:
            leaves.append(node)
        elif expanded:
            post_order.append(node)
        else:
            stack.append((node, True))
            stack.extend((k, False) for k in reversed(kids))
    frames = _PartFrames(leaves)
    first_leaf = {p: p for p in leaves}  # a node's frame is named by its first leaf
    for node in post_order:
        kids = graph.children[node]
        first_leaf[node] = first_leaf[kids[0]]
        _place_children(node, kids, [first_leaf[k] for k in kids], frames, edges_of[node], attach, alpha)
    return {p: frames.pose(p) for p in leaves}


class _PartFrames:
    """Each part's pose in the frame of the sub-assembly it has been placed into so far (a weighted
    union-find over parts: ``link`` places a whole frame into another, ``pose`` composes up the chain).

    A chain of two links composes exactly as nesting the frames would (``a ∘ b``); deeper chains are
    compressed as they are found, so their products associate differently (last-bit differences only)."""

    def __init__(self, parts: Sequence[str]):
        self._up: dict[str, str] = {}
        self._rel: dict[str, Pose] = {p: Pose.identity() for p in parts}

    def pose(self, part: str) -> Pose:
        """``part``'s pose in its current frame, compressing the chain to its representative."""
        path = []
        while part in self._up:
            path.append(part)
            part = self._up[part]
        if len(path) < 2:
            return self._rel[path[0]] if path else Pose.identity()
        root, above = part, self._rel[path[-1]]
        for p in reversed(path[:-1]):  # from the representative down: each pose relative to the root
            above = above.compose(self._rel[p])
            self._rel[p], self._up[p] = above, root
        return above

    def link(self, frame: str, into: str, pose: Pose) -> None:
        """Place the frame represented by ``frame`` at ``pose`` in the frame represented by ``into``."""
        self._up[frame], self._rel[frame] = into, pose


def _place_children(
    node: str,
    kids: Sequence[str],
    reps: Sequence[str],
    frames: _PartFrames,
    edges: list[Any],
    attach: Callable[[AttachmentRef], tuple[ArrayLike, ArrayLike]],
    alpha: float,
) -> None:
    """Place ``node``'s other children in its frame (its first child's), one edge at a time, always through
    the first edge (in the graph's order) that joins a placed child to an unplaced one, and link them."""
    rep_of = dict(zip(kids, reps, strict=True))
    placed: dict[str, Pose] = {kids[0]: Pose.identity()}
    incident: dict[str, list[int]] = defaultdict(list)
    for i, e in enumerate(edges):
        incident[e.nodes[0]].append(i)
        incident[e.nodes[1]].append(i)
    frontier = list(incident[kids[0]])
    heapq.heapify(frontier)
    while len(placed) < len(kids):
        if not frontier:  # pragma: no cover - validate() guarantees connected children
            raise ValueError(f"children of {node!r} are not connected")
        e = edges[heapq.heappop(frontier)]
        a, b = e.nodes
        if (a in placed) == (b in placed):
            continue
        anchor, moving = (a, b) if a in placed else (b, a)
        refs_anchor = [i.attachment_1 if anchor == a else i.attachment_2 for i in e.instances]
        refs_moving = [i.attachment_2 if anchor == a else i.attachment_1 for i in e.instances]
        xb, nb = _points_from(attach, refs_anchor, frames.pose)  # the anchor is linked: node's frame
        xa, na = _points_from(attach, refs_moving, frames.pose)  # the moving child's own frame
        pose = align(xa, na, xb, nb, alpha)
        if pose.free_axis is None and placed[anchor].free_axis is not None:
            # placed relative to something whose rotation was a canonical choice: say so
            pose = replace(pose, free_axis=placed[anchor].free_axis)
        placed[moving] = pose
        frames.link(rep_of[moving], reps[0], pose)
        for i in incident[moving]:
            heapq.heappush(frontier, i)


def _points_from(
    attach: Callable[[AttachmentRef], tuple[ArrayLike, ArrayLike]],
    refs: list[AttachmentRef],
    pose_of: Callable[[str], Pose],
) -> tuple[FloatArray, FloatArray]:
    """Positions and normals of ``refs``, mapped through each part's pose ``pose_of(part)``."""
    pos, nrm = [], []
    for ref in refs:
        x, n = attach(ref)
        pose = pose_of(ref.part)
        pos.append(pose.apply(x))
        nrm.append(pose.rotate(n))
    return np.array(pos), np.array(nrm)


def connector_poses(graph: AssemblyGraph, part_poses: Mapping[str, Pose]) -> dict[str, Pose]:
    """The seated pose of every connector (dowel / screw instance), in the frame of ``part_poses``.

    Each connector is aligned to the attachment its operation names on the fixed side (a dowel's
    ``lower`` end into its hole, a screw's ``shank`` point onto the threaded part's attachment).
    """
    out: dict[str, Pose] = {}
    for op in graph.operations():
        if op.stage not in ("connector_insertion", "fastening"):
            continue
        fixed_ref, conn_ref = op.pairs[0]
        xb, nb = _points_from(graph.attachment, [fixed_ref], part_poses.__getitem__)
        xa, na = graph.attachment(conn_ref)
        out[conn_ref.part] = align(xa, na, xb, nb)
    return out


def noisy_alignment_metrics(
    graph: AssemblyGraph,
    noise: float,
    clouds: Mapping[str, ArrayLike],
    trials: int = 20,
    seed: int = 0,
    alpha: float = 1.0,
) -> PoseMetrics:
    """Table 3 metrics of :func:`align_graph` when every attachment position carries annotation noise.

    Each trial adds independent Gaussian noise of standard deviation ``noise`` (m, per axis) to every
    attachment position; normals stay exact. The noise-free alignment is the ground truth.
    """
    rng = np.random.default_rng(seed)
    truth = align_graph(graph, alpha)
    rows = []
    for _ in range(trials):
        overrides = {
            (p.id, a.id): (np.asarray(a.position) + rng.normal(scale=noise, size=3), a.normal)
            for p in graph.parts
            for a in p.attachments
        }
        rows.append(pose_metrics(align_graph(graph, alpha, overrides), truth, clouds))
    return PoseMetrics(*np.mean(np.array(rows), axis=0).tolist())
