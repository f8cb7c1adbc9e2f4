"""Per-operation plans, made once per env: which body the gripper holds, which fixed body its ground truth
is relative to, the mated site pairs, the frame that puts the insertion axis up, the start lift, the
step budget and the welds the operation creates when it is fastened."""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np

from .alignment import connector_poses
from .geometry import Pose, shortest_arc
from .graph import Operation
from .model import SceneIndex, thread_capture
from .registry import operation_budget
from .task import Task


@dataclass(frozen=True, eq=False, kw_only=True)
class OperationPlan:
    """How one connection operation runs (ids looked up once)."""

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
    screw_capture: float  # how far off the pilot's axis the screw's tip can catch (m), 0 if no screw
    pitch: float  # thread pitch of a fastening's screw (m), else 0
    welds: list[int]  # connection welds created when the operation is fastened
    diameter: float  # catalogue diameter (or width) of the held attachment (m), 0 if unknown
    depth: float  # catalogue insertion depth of the held attachment (m), 0 if unknown


def design_poses(task: Task) -> dict[str, Pose]:
    """Every body's pose in the assembled design: parts from the task, connectors seated in their holes."""
    parts = {pid: p.pose for pid, p in task.parts.items()}
    return {**parts, **connector_poses(task.graph, parts)}


def bounding_points(task: Task, body: str) -> np.ndarray:
    """Points that bound a body's collision geometry (its frame), for resting it on the table."""
    g = task.graph
    if body in task.parts:
        c = task.parts[body].collision
        pts = [c.boxes[:, :3] + np.array(s) * c.boxes[:, 3:] for s in itertools.product((-1, 1), repeat=3)]
        pts += [c.cylinders[:, :3] + s * c.cylinders[:, 3:6] * c.cylinders[:, 7:8] for s in (-1, 1)]
        pts += list(c.convex)
        return np.concatenate([np.reshape(p, (-1, 3)) for p in pts if np.size(p)])
    spec = g.connector_of(body)
    return np.array([[0, 0, -spec.length], [0, 0, spec.length]], dtype=float)


def held_attachment_size(task: Task, op: Operation) -> tuple[float, float]:
    """Catalogue ``(diameter, depth)`` of the operation's held attachment (m; 0 where the graph gives none):
    a part's feature from its attachment, a held connector (a dowel, a screw) from its catalogue entry and
    the depth of the hole it goes into. What a manual states, not where anything is."""
    g = task.graph
    fixed, held = op.pairs[0]
    if held.part in g.part_by_id:
        a = g.part_by_id[held.part].attachment_by_id[held.point]
        return a.diameter or 0.0, a.depth or 0.0
    spec = g.connector_of(held.part)
    hole = g.part_by_id[fixed.part].attachment_by_id[fixed.point] if fixed.part in g.part_by_id else None
    return spec.diameter, (hole.depth or 0.0) if hole is not None else 0.0


def operation_welds(task: Task, index: SceneIndex, op: Operation) -> list[int]:
    """Connection welds an operation creates when its connections are fastened."""
    g = task.graph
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
    # a pair of static bodies has no weld: nothing moves them
    return [index.pair_weld[p] for p in sorted(pairs, key=sorted) if not p <= index.static]


def plan_operation(
    task: Task,
    index: SceneIndex,
    design: dict[str, Pose],
    op: Operation,
    start_height: float,
    insertion_budget: int,
    screw_budget: int,
) -> OperationPlan:
    """The plan of one operation of ``task`` in the scene ``index``."""
    g = task.graph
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
        float((bounding_points(task, b) @ (R @ design[b].R).T + R @ design[b].t)[:, 2].min())
        for b in op.fixed
    )
    frame = Pose(R, np.array([-target[0], -target[1], -lowest]))
    screw = op.instances[0] if op.stage == "fastening" else None
    tip, lift, capture = 0.0, start_height, 0.0
    if screw is not None:
        inst = g.instance_by_id[screw]
        connector = g.connector_of(inst.id)
        clamp = g.part_by_id[inst.attachment_2.part].attachment_by_id[inst.attachment_2.point].depth or 0.0
        tip, lift = connector.length - clamp, connector.length + start_height
        capture = thread_capture(connector.diameter)
    pairs = [(index.sites[str(a)], index.sites[str(b)]) for a, b in op.pairs]
    pitch = (
        (g.connector_by_id[op.connector].pitch or 0.0) if op.stage == "fastening" and op.connector else 0.0
    )
    diameter, depth = held_attachment_size(task, op)
    return OperationPlan(
        op=op,
        grasp=held_ref.part,
        reference=reference,
        pairs=pairs,
        frame=frame,
        lift=lift,
        budget=operation_budget(op, insertion_budget, screw_budget),
        axisymmetric=held_ref.part in g.instance_by_id,
        screw=screw,
        screw_tip=tip,
        screw_capture=capture,
        pitch=pitch,
        welds=operation_welds(task, index, op),
        diameter=diameter,
        depth=depth,
    )
