"""Validation of the graph's semantics (on the dataclasses, so it also checks hand-built graphs)."""

from __future__ import annotations

import math
import re
from collections.abc import Iterable
from typing import TYPE_CHECKING, Any

from .schema import (
    ATTACHMENT_KINDS,
    CONNECTION_TYPES,
    CONNECTOR_TYPES,
    KIND_PAIRS,
    LAYOUT_TOLERANCE,
    UNIT_TOLERANCE,
    ConnectionInstance,
    GraphError,
    Part,
)

if TYPE_CHECKING:
    from .model import AssemblyGraph

#: Size limits (:class:`GraphError` beyond them): nodes (parts and sub-assemblies), children of one
#: sub-assembly, depth of the composition tree, connection instances, attachments of one part. Every check
#: and the planning are near-linear within them (a 10 000-part graph validates and plans in about a second;
#: ``benchmarks/graph_scale.py``); an operation lists its fixed bodies, so one sub-assembly of very many
#: children would make the plan quadratic in memory.
MAX_NODES = 20_000
MAX_CHILDREN = 1_000
MAX_DEPTH = 1_000
MAX_INSTANCES = 50_000
MAX_ATTACHMENTS = 1_000
#: Magnitude bounds (m): positions within MAX_COORDINATE of their part's origin, sizes (diameters, depths,
#: lengths, pitches) at most MAX_SIZE: beyond them the simulation overflows long before it means anything.
MAX_COORDINATE = 100.0
MAX_SIZE = 10.0
#: Names listed in an error message, at most.
LISTED = 20


def listing(names: Iterable[str]) -> str:
    """``a, b, c`` for an error message, cut after :data:`LISTED` names (``... and N more``)."""
    names = list(names)
    head = ", ".join(names[:LISTED])
    return head if len(names) <= LISTED else f"{head}, ... and {len(names) - LISTED} more"


def validate_graph(g: AssemblyGraph) -> None:
    """Check every rule of the representation; raises :class:`GraphError` naming the JSON path."""
    _check_sizes(g)
    _check_ids(g)
    _check_attachments(g)
    _check_connectors(g)
    spans = _check_tree(g)
    _check_equivalence(g)
    _check_connections(g, spans)


def _check_sizes(g: AssemblyGraph) -> None:
    n_nodes = len(g.parts) + len(g.assemblies)
    n_instances = sum(len(e.instances) for e in g.connections)
    for count, limit, what in (
        (n_nodes, MAX_NODES, "parts and sub-assemblies"),
        (n_instances, MAX_INSTANCES, "connection instances"),
    ):
        if count > limit:
            raise GraphError("$", f"{count} {what}: at most {limit} are supported")
    for i, p in enumerate(g.parts):
        if len(p.attachments) > MAX_ATTACHMENTS:
            raise GraphError(
                f"parts[{i}].attachments", f"{len(p.attachments)} attachments: at most {MAX_ATTACHMENTS}"
            )


#: Ids become MuJoCo names, site names (``part/attachment``) and file names: letters, digits, ``_``, ``-``
#: and ``.`` (not first), at most 64 characters, and not MuJoCo's ``world``.
ID_PATTERN = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.-]{0,63}")
RESERVED_IDS = frozenset({"world"})


def check_id(identifier: object, path: str) -> None:
    """Raise :class:`GraphError` at ``path`` unless ``identifier`` is a safe id (:data:`ID_PATTERN`)."""
    if not isinstance(identifier, str) or not ID_PATTERN.fullmatch(identifier) or identifier in RESERVED_IDS:
        raise GraphError(
            path,
            f"id {identifier!r} must be 1-64 letters, digits, '_', '-' or '.' (not first), and not 'world'",
        )


def _check_ids(g: AssemblyGraph) -> None:
    seen: dict[str, str] = {}

    def claim(identifier: str, path: str) -> None:
        check_id(identifier, path)
        if identifier in seen:
            raise GraphError(path, f"duplicate id {identifier!r} (already used at {seen[identifier]})")
        seen[identifier] = path

    for i, p in enumerate(g.parts):
        claim(p.id, f"parts[{i}].id")
    for i, a in enumerate(g.assemblies):
        claim(a.id, f"assemblies[{i}].id")
    for i, e in enumerate(g.connections):
        for j, inst in enumerate(e.instances):
            claim(inst.id, f"connections[{i}].instances[{j}].id")
    connector_ids: dict[str, str] = {}
    for i, c in enumerate(g.connectors):
        check_id(c.id, f"connectors[{i}].id")
        if c.id in connector_ids:
            raise GraphError(f"connectors[{i}].id", f"duplicate connector id {c.id!r}")
        connector_ids[c.id] = f"connectors[{i}]"
    if not g.parts:
        raise GraphError("parts", "a graph needs at least one part")


def _check_attachments(g: AssemblyGraph) -> None:
    for i, p in enumerate(g.parts):
        ids: set[str] = set()
        for j, a in enumerate(p.attachments):
            path = f"parts[{i}].attachments[{j}]"
            check_id(a.id, f"{path}.id")
            if a.id in ids:
                raise GraphError(f"{path}.id", f"duplicate attachment id {a.id!r} on part {p.id!r}")
            ids.add(a.id)
            if a.kind not in ATTACHMENT_KINDS:
                raise GraphError(f"{path}.kind", f"{a.kind!r} is not one of: {', '.join(ATTACHMENT_KINDS)}")
            values = (*a.position, *a.normal)
            if not all(math.isfinite(v) for v in values):
                raise GraphError(path, "position and normal must be finite (no NaN or inf)")
            if max(abs(v) for v in a.position) > MAX_COORDINATE:
                raise GraphError(
                    f"{path}.position", f"must lie within {MAX_COORDINATE:g} m of the part's origin"
                )
            for key in ("diameter", "depth"):
                v = getattr(a, key)
                if v is not None and not (math.isfinite(v) and 0 < v <= MAX_SIZE):
                    raise GraphError(
                        f"{path}.{key}", f"must be a positive number of at most {MAX_SIZE:g} m, got {v!r}"
                    )
            norm = math.sqrt(sum(v * v for v in a.normal))
            if abs(norm - 1.0) > UNIT_TOLERANCE:
                raise GraphError(f"{path}.normal", f"must be a unit vector, has length {norm:.6g}")


def _check_connectors(g: AssemblyGraph) -> None:
    for i, c in enumerate(g.connectors):
        path = f"connectors[{i}]"
        if c.type not in CONNECTOR_TYPES:
            raise GraphError(f"{path}.type", f"{c.type!r} is not one of: {', '.join(CONNECTOR_TYPES)}")
        for key in ("diameter", "length"):
            v = getattr(c, key)
            if not (math.isfinite(v) and 0 < v <= MAX_SIZE):
                raise GraphError(
                    f"{path}.{key}", f"must be a positive number of at most {MAX_SIZE:g} m, got {v!r}"
                )
        if c.type == "screw" and (
            c.pitch is None or not (math.isfinite(c.pitch) and 0 < c.pitch <= MAX_SIZE)
        ):
            raise GraphError(f"{path}.pitch", "a screw needs a positive pitch (m per turn)")
        if c.type == "dowel" and c.pitch is not None:
            raise GraphError(f"{path}.pitch", "only screws have a pitch")


class Spans:
    """Where every node sits in a depth-first walk of the composition tree: ``b`` is under ``a`` exactly
    when ``enter[a] <= enter[b] < leave[a]`` (an ancestry test in constant time)."""

    def __init__(self, enter: dict[str, int], leave: dict[str, int]):
        self.enter, self.leave = enter, leave

    def under(self, node: str, ancestor: str) -> bool:
        return self.enter[ancestor] <= self.enter[node] < self.leave[ancestor]


def _check_tree(g: AssemblyGraph) -> Spans:
    nodes = set(g.node_ids)
    parts = set(g.part_by_id)
    parent_of: dict[str, str] = {}
    child_count: dict[str, int] = {}
    for i, (parent, child) in enumerate(g.composition):
        for k, n in ((0, parent), (1, child)):
            if n not in nodes:
                raise GraphError(
                    f"composition[{i}][{k}]", f"unknown node {n!r}; valid nodes: {listing(sorted(nodes))}"
                )
        if parent in parts:
            raise GraphError(
                f"composition[{i}][0]", f"part {parent!r} cannot have children (only sub-assemblies can)"
            )
        if parent == child:
            raise GraphError(f"composition[{i}]", f"node {parent!r} cannot be its own child")
        if child in parent_of:
            raise GraphError(
                f"composition[{i}][1]", f"{child!r} has two parents: {parent_of[child]!r} and {parent!r}"
            )
        parent_of[child] = parent
        child_count[parent] = child_count.get(parent, 0) + 1
        if child_count[parent] > MAX_CHILDREN:
            raise GraphError(f"composition[{i}]", f"{parent!r} has more than {MAX_CHILDREN} children")
    roots = sorted(n for n in nodes if n not in parent_of)
    if not roots:  # every node has a parent: the parent links go round in a cycle
        raise GraphError(
            "composition",
            "the composition must be a tree with one root, found no root: every node has a parent, so the "
            f"composition edges form a cycle (nodes: {listing(sorted(nodes))})",
        )
    if len(roots) != 1:
        raise GraphError(
            "composition", f"the composition must be a tree with one root, found roots {listing(roots)}"
        )
    # Walk down from the root (iteratively: any depth); a node it never reaches sits on a cycle's branch.
    enter: dict[str, int] = {}
    leave: dict[str, int] = {}
    stack: list[tuple[str, int, bool]] = [(roots[0], 0, False)]
    clock = 0
    while stack:
        n, depth, done = stack.pop()
        if done:
            leave[n] = clock
            continue
        if depth > MAX_DEPTH:
            raise GraphError("composition", f"the composition is deeper than {MAX_DEPTH} levels (at {n!r})")
        enter[n] = clock
        clock += 1
        stack.append((n, depth, True))
        stack.extend((k, depth + 1, False) for k in reversed(g.children.get(n, ())))
    if len(enter) != len(nodes):
        cur = min(nodes - enter.keys())
        seen = {cur}
        while parent_of[cur] not in seen:  # every unreached node's chain of parents loops
            cur = parent_of[cur]
            seen.add(cur)
        raise GraphError("composition", f"cycle through {parent_of[cur]!r}")
    for i, a in enumerate(g.assemblies):
        if child_count.get(a.id, 0) < 2:
            raise GraphError(f"assemblies[{i}]", f"sub-assembly {a.id!r} needs at least two children")
    return Spans(enter, leave)


def _layout(p: Part) -> list[tuple[Any, ...]]:
    return sorted((a.id, a.kind, a.position, a.normal, a.diameter, a.depth) for a in p.attachments)


def _same_layout(a: Part, b: Part) -> bool:
    la, lb = _layout(a), _layout(b)
    if len(la) != len(lb):
        return False
    for x, y in zip(la, lb, strict=True):
        if x[0] != y[0] or x[1] != y[1] or x[4:] != y[4:]:
            return False
        if any(abs(u - v) > LAYOUT_TOLERANCE for u, v in zip((*x[2], *x[3]), (*y[2], *y[3]), strict=True)):
            return False
    return True


def _check_equivalence(g: AssemblyGraph) -> None:
    for i, (a, b) in enumerate(g.equivalence):
        for k, n in ((0, a), (1, b)):
            if n not in g.part_by_id:
                raise GraphError(
                    f"equivalence[{i}][{k}]",
                    f"{n!r} is not a part; valid parts: {listing(sorted(g.part_by_id))}",
                )
        if a == b:
            raise GraphError(f"equivalence[{i}]", f"part {a!r} is trivially equivalent to itself")
        if not _same_layout(g.part_by_id[a], g.part_by_id[b]):
            raise GraphError(f"equivalence[{i}]", f"parts {a!r} and {b!r} have different attachment layouts")


def _check_connections(g: AssemblyGraph, spans: Spans) -> None:
    nodes = set(g.node_ids)
    parent = g.parent
    used: dict[tuple[str, str], str] = {}
    seen_pairs: dict[frozenset[str], int] = {}
    for i, e in enumerate(g.connections):
        p = f"connections[{i}]"
        for k, n in enumerate(e.nodes):
            if n not in nodes:
                raise GraphError(
                    f"{p}.nodes[{k}]", f"unknown node {n!r}; valid nodes: {listing(sorted(nodes))}"
                )
        a, b = e.nodes
        if a == b:
            raise GraphError(f"{p}.nodes", f"a connection needs two different nodes, got {a!r} twice")
        if parent.get(a) is None or parent.get(a) != parent.get(b):
            raise GraphError(
                f"{p}.nodes",
                f"{a!r} and {b!r} are not siblings (parents {parent.get(a)!r}, {parent.get(b)!r})",
            )
        key = frozenset(e.nodes)
        if key in seen_pairs:
            raise GraphError(
                f"{p}.nodes",
                f"{a!r} and {b!r} are already connected by connections[{seen_pairs[key]}]; merge the instances",
            )
        seen_pairs[key] = i
        if not e.instances:
            raise GraphError(f"{p}.instances", "a connection edge needs at least one instance")
        for j, inst in enumerate(e.instances):
            q = f"{p}.instances[{j}]"
            _check_instance(g, inst, q, e.nodes, used, spans)
    # Children of every sub-assembly must be joined into one component by connection edges (union-find).
    rep = {n: n for n in nodes}

    def find(x: str) -> str:
        while rep[x] != x:
            rep[x] = rep[rep[x]]
            x = rep[x]
        return x

    for e in g.connections:  # the ends are siblings (checked above)
        rep[find(e.nodes[0])] = find(e.nodes[1])
    for asm in g.assemblies:
        kids = g.children[asm.id]
        missing = [k for k in kids if find(k) != find(kids[0])]
        if missing:
            raise GraphError(
                "connections",
                f"children of {asm.id!r} are not all connected: [{listing(map(repr, missing))}] are not "
                f"joined to {kids[0]!r}",
            )


def _check_instance(
    g: AssemblyGraph,
    inst: ConnectionInstance,
    q: str,
    ends: tuple[str, str],
    used: dict[tuple[str, str], str],
    spans: Spans,
) -> None:
    if inst.type not in CONNECTION_TYPES:
        raise GraphError(f"{q}.type", f"{inst.type!r} is not one of: {', '.join(CONNECTION_TYPES)}")
    if inst.type == "mortise_tenon":
        if inst.connector is not None:
            raise GraphError(f"{q}.connector", "a mortise_tenon joint has no connector; use null")
    else:
        if inst.connector is None:
            raise GraphError(
                f"{q}.connector",
                f"a {inst.type} connection needs a connector; valid: {_connectors_of(g, inst.type)}",
            )
        spec = g.connector_by_id.get(inst.connector)
        if spec is None:
            raise GraphError(
                f"{q}.connector",
                f"unknown connector {inst.connector!r}; valid: {_connectors_of(g, inst.type)}",
            )
        if spec.type != inst.type:
            raise GraphError(
                f"{q}.connector",
                f"connector {inst.connector!r} is a {spec.type}, not a {inst.type}; valid: {_connectors_of(g, inst.type)}",
            )
    kinds = []
    for side, ref, end in (
        ("attachment_1", inst.attachment_1, ends[0]),
        ("attachment_2", inst.attachment_2, ends[1]),
    ):
        path = f"{q}.{side}"
        part = g.part_by_id.get(ref.part)
        if part is None:
            raise GraphError(
                f"{path}.part", f"unknown part {ref.part!r}; valid parts: {listing(sorted(g.part_by_id))}"
            )
        if not spans.under(ref.part, end):
            raise GraphError(
                f"{path}.part",
                f"part {ref.part!r} is not under {end!r}; valid parts: {listing(g.leaves(end))}",
            )
        att = part.attachment_by_id.get(ref.point)
        if att is None:
            raise GraphError(
                f"{path}.point",
                f"part {ref.part!r} has no attachment {ref.point!r}; valid: {listing(part.attachment_by_id)}",
            )
        key = (ref.part, ref.point)
        if key in used:
            raise GraphError(path, f"attachment {ref} is already used by {used[key]}")
        used[key] = q
        kinds.append(att.kind)
    if frozenset(kinds) not in KIND_PAIRS[inst.type]:
        # a one-kind pair such as {hole} means hole + hole
        pairs = sorted(sorted(pair) * (3 - len(pair)) for pair in KIND_PAIRS[inst.type])
        valid = "; ".join(" + ".join(pair) for pair in pairs)
        raise GraphError(
            q, f"a {inst.type} cannot join a {kinds[0]} and a {kinds[1]}; valid kind pairs: {valid}"
        )


def _connectors_of(g: AssemblyGraph, ctype: str) -> str:
    ids = [c.id for c in g.connectors if c.type == ctype]
    return ", ".join(ids) if ids else f"(no {ctype} in the connectors catalogue)"
