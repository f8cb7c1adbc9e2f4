"""Operation planning: the ordered connection operations and the joins they come from (see
:meth:`AssemblyGraph.operations`)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

from .schema import AttachmentRef, ConnectionEdge, ConnectionInstance, Join, Operation

if TYPE_CHECKING:
    from .model import AssemblyGraph


@dataclass
class _Group:
    """Children of one sub-assembly joined so far, with the bodies and the latest operations in it."""

    members: set[str]
    bodies: list[str]
    frontier: set[int] = field(default_factory=set)


def plan_operations(g: AssemblyGraph) -> tuple[tuple[Operation, ...], tuple[Join, ...]]:
    """The graph's operations and the joins they come from (the rules are in
    :meth:`AssemblyGraph.operations`). Iterative (any depth) and near-linear: the edges are grouped by
    the sub-assembly they join once, and each group of children keeps the not yet joined edges to every
    other group, so a join finds its edges without scanning."""
    ops: list[Operation] = []
    joins: list[Join] = []
    edges_under: dict[str, list[ConnectionEdge]] = {}
    for e in g.connections:  # an edge joins two siblings: it belongs to their parent, in file order
        edges_under.setdefault(g.parent.get(e.nodes[0], ""), []).append(e)
    built: dict[str, _Group] = {}
    for node in _post_order(g):
        kids = g.children.get(node, ())
        if not kids:
            built[node] = _Group(members={node}, bodies=[node])
            continue
        groups = {
            k: _Group(members={k}, bodies=list(built[k].bodies), frontier=set(built[k].frontier))
            for k in kids
        }
        for k in kids:
            del built[k]
        edges = edges_under.get(node, [])
        between: dict[int, dict[int, list[int]]] = {id(x): {} for x in groups.values()}
        for ei, edge in enumerate(edges):
            a, b = id(groups[edge.nodes[0]]), id(groups[edge.nodes[1]])
            between[a].setdefault(b, []).append(ei)
            between[b].setdefault(a, []).append(ei)
        done: set[int] = set()
        for ei, edge in enumerate(edges):
            if ei in done:
                continue
            g1, g2 = groups[edge.nodes[0]], groups[edge.nodes[1]]
            if g1 is g2:  # unreachable by construction: a join gathers every edge between its groups
                continue
            fixed, held = (g2, g1) if len(g2.bodies) > len(g1.bodies) else (g1, g2)
            batch = sorted(between[id(fixed)].pop(id(held)))
            del between[id(held)][id(fixed)]
            for other, lst in between.pop(id(held)).items():  # the held group's other edges are now fixed's
                between[id(fixed)].setdefault(other, []).extend(lst)
                between[other].setdefault(id(fixed), []).extend(between[other].pop(id(held)))
            done.update(batch)
            first = len(ops)
            join_edges = [edges[ej] for ej in batch]
            start = (tuple(fixed.bodies), tuple(held.bodies))
            _join(g, node, fixed, held, join_edges, ops)
            instances = tuple(i.id for e in join_edges for i in e.instances)
            joins.append(Join(len(joins), node, *start, instances, tuple(range(first, len(ops)))))
            for m in held.members:
                groups[m] = fixed
            fixed.members |= held.members
        built[node] = groups[kids[0]]
    return tuple(ops), tuple(joins)


def _post_order(g: AssemblyGraph) -> list[str]:
    """Every node below and including the root, children (in composition order) before their parent."""
    order: list[str] = []
    stack: list[tuple[str, bool]] = [(g.root, False)]
    while stack:
        node, expanded = stack.pop()
        if expanded:
            order.append(node)
            continue
        stack.append((node, True))
        stack.extend((k, False) for k in reversed(g.children.get(node, ())))
    return order


def _sides(
    g: AssemblyGraph, inst: ConnectionInstance, edge: ConnectionEdge, fixed: _Group
) -> tuple[AttachmentRef, AttachmentRef]:
    """``(fixed-side ref, held-side ref)`` of an instance."""
    if edge.nodes[0] in fixed.members:
        return inst.attachment_1, inst.attachment_2
    return inst.attachment_2, inst.attachment_1


def _join(
    g: AssemblyGraph,
    node: str,
    fixed: _Group,
    held: _Group,
    edges: list[ConnectionEdge],
    ops: list[Operation],
) -> None:
    items = [(e, i) for e in edges for i in e.instances]
    dowels = [(e, i) for e, i in items if i.type == "dowel"]
    tenons = [(e, i) for e, i in items if i.type == "mortise_tenon"]
    screws = [(e, i) for e, i in items if i.type == "screw"]

    def add(**kw: Any) -> int:
        deps = tuple(sorted(kw.pop("deps")))
        op = Operation(index=len(ops), depends_on=deps, **kw)
        ops.append(op)
        return op.index

    dowel_ops: list[int] = []
    for e, inst in dowels:
        fixed_ref, _ = _sides(g, inst, e, fixed)
        idx = add(
            type="dowel",
            stage="connector_insertion",
            node=node,
            held=(inst.id,),
            fixed=tuple(fixed.bodies),
            connector=inst.connector,
            instances=(inst.id,),
            pairs=((fixed_ref, AttachmentRef(inst.id, "lower")),),
            deps=fixed.frontier,
        )
        dowel_ops.append(idx)
        fixed.bodies.append(inst.id)
    insertion: int | None = None
    if tenons or dowels:
        pairs = []
        for e, inst in tenons:
            pairs.append(_sides(g, inst, e, fixed))
        for e, inst in dowels:
            _, held_ref = _sides(g, inst, e, fixed)
            pairs.append((AttachmentRef(inst.id, "upper"), held_ref))
        insertion = add(
            type="dowel" if dowels else "mortise_tenon",
            stage="insertion",
            node=node,
            held=tuple(held.bodies),
            fixed=tuple(fixed.bodies),
            connector=dowels[0][1].connector if dowels else None,
            instances=tuple(i.id for _, i in tenons + dowels),
            pairs=tuple(pairs),
            deps=held.frontier | (set(dowel_ops) if dowel_ops else fixed.frontier),
        )
    union = fixed.bodies + held.bodies
    screw_ops: list[int] = []
    for _, inst in screws:
        thread_ref = inst.attachment_1
        idx = add(
            type="screw",
            stage="fastening",
            node=node,
            held=(inst.id,),
            fixed=tuple(union),
            connector=inst.connector,
            instances=(inst.id,),
            pairs=((thread_ref, AttachmentRef(inst.id, "shank")),),
            deps={insertion} if insertion is not None else fixed.frontier | held.frontier,
        )
        screw_ops.append(idx)
        union.append(inst.id)
    fixed.bodies = union
    if screw_ops:
        fixed.frontier = set(screw_ops)
    elif insertion is not None:
        fixed.frontier = {insertion}
    else:  # pragma: no cover - a join always has at least one instance
        fixed.frontier |= held.frontier
