"""Hierarchical assembly graph (Manual2Skill++ Section III-A).

``G = {V, E_comp, E_eqv, E_conn}``: leaves are atomic parts, inner nodes sub-assemblies, one root is the
product. Composition edges run parent -> child, equivalence edges join identical (interchangeable) parts and
connection edges join siblings; each connection edge holds one or more *connection instances*
``{type, connector, attachment_1, attachment_2}`` whose attachment points live in the parts' local frames.

Everything is a frozen dataclass. :func:`load_graph` parses and validates in one go and never returns a
half-valid graph: any problem raises :class:`GraphError` naming the JSON path of the offending field and,
where it applies, the valid choices.

Conventions (documented once, used by the simulator):

* ``attachment_1`` lies on a part under ``nodes[0]`` of its edge, ``attachment_2`` under ``nodes[1]``.
* Attachment positions sit on the mating interface (a hole's mouth, a tenon's shoulder), normals point out
  of the part, so at the assembled pose mated points coincide and their normals are opposite (eq. 1).
* A dowel's frame has its origin at its middle and its axis along +z; it enters the hole on the *fixed*
  side of its join first (``lower`` end), then the held part is pushed onto its ``upper`` end.
* A screw threads into the part of ``attachment_1`` and clamps the part of ``attachment_2``. Its frame has
  the origin on its axis at the joint interface once fastened, +z towards the head.
* A join whose edges hold only screws clamps the two components at their aligned pose (a fixture) and
  drives the screws; it adds no insertion operation.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Any, Literal, get_args

SCHEMA_VERSION = 1

ConnectionType = Literal["mortise_tenon", "dowel", "screw"]
ConnectorType = Literal["dowel", "screw"]
AttachmentKind = Literal["hole", "peg", "tenon", "mortise", "screw_hole", "stud", "socket"]
Stage = Literal["connector_insertion", "insertion", "fastening"]

CONNECTION_TYPES: tuple[str, ...] = get_args(ConnectionType)
CONNECTOR_TYPES: tuple[str, ...] = get_args(ConnectorType)
ATTACHMENT_KINDS: tuple[str, ...] = get_args(AttachmentKind)

#: Which attachment kinds may be mated by each connection type (unordered pairs).
KIND_PAIRS: dict[str, frozenset[frozenset[str]]] = {
    "mortise_tenon": frozenset(
        {frozenset({"tenon", "mortise"}), frozenset({"stud", "socket"}), frozenset({"peg", "hole"})}
    ),
    "dowel": frozenset({frozenset({"hole"})}),
    "screw": frozenset({frozenset({"screw_hole"})}),
}

#: Tolerance for "unit" normals and for comparing attachment layouts of equivalent parts.
UNIT_TOLERANCE = 1e-6
LAYOUT_TOLERANCE = 1e-9


class GraphError(ValueError):
    """An assembly graph is malformed; the message starts with the JSON path of the offending field."""

    def __init__(self, path: str, message: str):
        self.path = path
        super().__init__(f"{path}: {message}")


Vec3 = tuple[float, float, float]


@dataclass(frozen=True)
class Attachment:
    """An attachment point on a part: where a connector or a mating feature goes.

    ``position`` (m) and unit ``normal`` are in the part's local frame; ``diameter`` and ``depth`` (m)
    describe the feature (hole / peg / stud size and depth or height) where known.
    """

    id: str
    kind: AttachmentKind
    position: Vec3
    normal: Vec3
    diameter: float | None = None
    depth: float | None = None


@dataclass(frozen=True)
class Part:
    """An atomic part (a leaf node). ``geometry`` names its mesh / asset, relative to the task's folder."""

    id: str
    name: str
    attachments: tuple[Attachment, ...] = ()
    geometry: str | None = None

    @cached_property
    def attachment_by_id(self) -> dict[str, Attachment]:
        return {a.id: a for a in self.attachments}


@dataclass(frozen=True)
class ConnectorSpec:
    """A connector kind of the catalogue (e.g. an 8 x 30 mm dowel); every connection instance that
    names it is one physical connector of this kind. Sizes in metres; ``pitch`` (m/turn) for screws."""

    id: str
    type: ConnectorType
    diameter: float
    length: float
    pitch: float | None = None

    def points(self) -> dict[str, tuple[Vec3, Vec3]]:
        """The connector's own attachment points in its frame, ``name -> (position, normal)``."""
        if self.type == "dowel":
            return {"lower": ((0.0, 0.0, 0.0), (0.0, 0.0, -1.0)), "upper": ((0.0, 0.0, 0.0), (0.0, 0.0, 1.0))}
        return {"shank": ((0.0, 0.0, 0.0), (0.0, 0.0, -1.0))}


@dataclass(frozen=True)
class Assembly:
    """A sub-assembly (an inner node) or the product (the root)."""

    id: str
    name: str


@dataclass(frozen=True)
class AttachmentRef:
    """Names an attachment point: ``part`` is a part id (or a connector-instance id for a connector's own
    points such as a dowel's ``lower`` end) and ``point`` an attachment id on it."""

    part: str
    point: str

    def __str__(self) -> str:
        return f"{self.part}/{self.point}"


@dataclass(frozen=True)
class ConnectionInstance:
    """One physical connection: a pair of attachment points joined by a connector (none for
    mortise-tenon). ``id`` is unique in the graph and names the connector body in the simulator."""

    id: str
    type: ConnectionType
    connector: str | None
    attachment_1: AttachmentRef
    attachment_2: AttachmentRef


@dataclass(frozen=True)
class ConnectionEdge:
    """A connection edge between two sibling nodes, holding >= 1 connection instances."""

    nodes: tuple[str, str]
    instances: tuple[ConnectionInstance, ...]


@dataclass(frozen=True)
class Operation:
    """One connection operation (a benchmark *step*), in execution order.

    Attributes:
        index: Position in :meth:`AssemblyGraph.operations`.
        type: Connection type the operation realises.
        stage: ``connector_insertion`` (a dowel into the fixed component), ``insertion`` (the held
            component onto tenons / dowels of the fixed one) or ``fastening`` (driving one screw).
        node: The sub-assembly whose children this operation joins.
        held: Bodies that move: part ids and connector-instance ids.
        fixed: Bodies resting on the table (everything already joined to the fixed side).
        connector: Catalogue id of the connector involved, ``None`` for a mortise-tenon insertion.
        instances: Ids of the connection instances this operation completes or advances.
        pairs: Attachment pairs ``(fixed side, held side)`` brought together by this operation.
        depends_on: Indices of the earlier operations it directly builds on.
    """

    index: int
    type: ConnectionType
    stage: Stage
    node: str
    held: tuple[str, ...]
    fixed: tuple[str, ...]
    connector: str | None
    instances: tuple[str, ...]
    pairs: tuple[tuple[AttachmentRef, AttachmentRef], ...]
    depends_on: tuple[int, ...]


@dataclass(frozen=True)
class AssemblyGraph:
    """The hierarchical assembly graph. Build it with :func:`load_graph` (which validates) or construct
    it directly and call :meth:`validate`."""

    name: str
    parts: tuple[Part, ...]
    assemblies: tuple[Assembly, ...]
    connectors: tuple[ConnectorSpec, ...]
    composition: tuple[tuple[str, str], ...]
    equivalence: tuple[tuple[str, str], ...]
    connections: tuple[ConnectionEdge, ...]
    schema_version: int = SCHEMA_VERSION

    # ---- lookups (computed once) -------------------------------------------------------------------
    @cached_property
    def part_by_id(self) -> dict[str, Part]:
        return {p.id: p for p in self.parts}

    @cached_property
    def assembly_by_id(self) -> dict[str, Assembly]:
        return {a.id: a for a in self.assemblies}

    @cached_property
    def connector_by_id(self) -> dict[str, ConnectorSpec]:
        return {c.id: c for c in self.connectors}

    @cached_property
    def instance_by_id(self) -> dict[str, ConnectionInstance]:
        return {i.id: i for e in self.connections for i in e.instances}

    @cached_property
    def children(self) -> dict[str, tuple[str, ...]]:
        """Children of every node in composition order (parts map to ``()``)."""
        out: dict[str, list[str]] = {n: [] for n in self.node_ids}
        for parent, child in self.composition:
            out.setdefault(parent, []).append(child)
        return {k: tuple(v) for k, v in out.items()}

    @cached_property
    def parent(self) -> dict[str, str]:
        return {child: parent for parent, child in self.composition}

    @cached_property
    def node_ids(self) -> tuple[str, ...]:
        return tuple(p.id for p in self.parts) + tuple(a.id for a in self.assemblies)

    @property
    def root(self) -> str:
        """The product node: the one assembly without a parent."""
        roots = [a.id for a in self.assemblies if a.id not in self.parent]
        if len(roots) != 1:
            raise GraphError("composition", f"expected exactly one root, found {sorted(roots)}")
        return roots[0]

    def leaves(self, node: str) -> tuple[str, ...]:
        """The parts under ``node`` (itself if it is a part), in composition order."""
        kids = self.children.get(node, ())
        if not kids:
            return (node,)
        return tuple(p for k in kids for p in self.leaves(k))

    def attachment(self, ref: AttachmentRef) -> tuple[Vec3, Vec3]:
        """``(position, normal)`` of an attachment, in its part's (or connector's) frame."""
        if ref.part in self.part_by_id:
            a = self.part_by_id[ref.part].attachment_by_id[ref.point]
            return a.position, a.normal
        inst = self.instance_by_id[ref.part]
        assert inst.connector is not None
        return self.connector_by_id[inst.connector].points()[ref.point]

    def equivalence_classes(self) -> dict[str, str]:
        """Maps every part id to a representative of its equivalence class (the smallest id)."""
        rep = {p.id: p.id for p in self.parts}

        def find(x: str) -> str:
            while rep[x] != x:
                rep[x] = rep[rep[x]]
                x = rep[x]
            return x

        for a, b in self.equivalence:
            ra, rb = find(a), find(b)
            if ra != rb:
                rep[max(ra, rb)] = min(ra, rb)
        return {p: find(p) for p in rep}

    # ---- validation --------------------------------------------------------------------------------
    def validate(self) -> AssemblyGraph:
        """Check every rule of the representation; returns ``self`` or raises :class:`GraphError`."""
        _validate(self)
        return self

    # ---- operations --------------------------------------------------------------------------------
    def operations(self) -> tuple[Operation, ...]:
        """The ordered connection operations, bottom-up through the hierarchy (deterministic).

        Children are built before their parent (post-order, composition order). Within a sub-assembly,
        connection edges are taken in file order; each edge whose ends are still in different groups
        starts a *join* of those two groups, which gathers every edge between them. The bigger group
        (by bodies; ties: the group of the edge's first node) is fixed, the other held. A join yields:
        one ``connector_insertion`` per dowel (into the fixed side), one ``insertion`` of the held group if
        it has tenons or dowels, and one ``fastening`` per screw.
        """
        return self._operations

    @cached_property
    def _operations(self) -> tuple[Operation, ...]:
        return tuple(_plan_operations(self))

    # ---- JSON --------------------------------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        """The graph as JSON-compatible data; :func:`load_graph` of it gives back an equal graph."""
        return {
            "schema_version": self.schema_version,
            "name": self.name,
            "connectors": [_drop_none(vars(c)) for c in self.connectors],
            "parts": [
                _drop_none(
                    {
                        "id": p.id,
                        "name": p.name,
                        "geometry": p.geometry,
                        "attachments": [
                            _drop_none({**vars(a), "position": list(a.position), "normal": list(a.normal)})
                            for a in p.attachments
                        ],
                    }
                )
                for p in self.parts
            ],
            "assemblies": [vars(a).copy() for a in self.assemblies],
            "composition": [list(e) for e in self.composition],
            "equivalence": [list(e) for e in self.equivalence],
            "connections": [
                {
                    "nodes": list(e.nodes),
                    "instances": [
                        {
                            "id": i.id,
                            "type": i.type,
                            "connector": i.connector,
                            "attachment_1": vars(i.attachment_1).copy(),
                            "attachment_2": vars(i.attachment_2).copy(),
                        }
                        for i in e.instances
                    ],
                }
                for e in self.connections
            ],
        }

    def to_json(self, indent: int | None = 2) -> str:
        """The graph as JSON text (see :meth:`to_dict`)."""
        return json.dumps(self.to_dict(), indent=indent)

    @classmethod
    def from_json(cls, text: str) -> AssemblyGraph:
        """Parse and validate JSON text."""
        try:
            data = json.loads(text)
        except json.JSONDecodeError as exc:
            raise GraphError("$", f"not valid JSON: {exc}") from exc
        return load_graph(data)

    def save(self, path: str | os.PathLike[str]) -> None:
        Path(path).write_text(self.to_json() + "\n")


def _drop_none(d: Mapping[str, Any]) -> dict[str, Any]:
    return {k: v for k, v in d.items() if v is not None and not k.startswith("_")}


# ================================================================================================
# Parsing: JSON types -> dataclasses. Every check names the JSON path.
# ================================================================================================


def load_graph(source: str | os.PathLike[str] | Mapping[str, Any]) -> AssemblyGraph:
    """Load and validate an assembly graph from a JSON file path or already-parsed JSON data.

    Raises:
        GraphError: on any malformed or inconsistent content (never a partially loaded graph).
        FileNotFoundError: if a path does not exist.
    """
    if isinstance(source, Mapping):
        data: Any = source
    else:
        text = Path(source).read_text()
        try:
            data = json.loads(text)
        except json.JSONDecodeError as exc:
            raise GraphError("$", f"{source} is not valid JSON: {exc}") from exc
    graph = _parse_graph(data)
    return graph.validate()


_TOP_KEYS = (
    "schema_version",
    "name",
    "connectors",
    "parts",
    "assemblies",
    "composition",
    "equivalence",
    "connections",
)


def _keys(obj: Any, path: str, required: Sequence[str], optional: Sequence[str] = ()) -> Mapping[str, Any]:
    if not isinstance(obj, Mapping):
        raise GraphError(path, f"expected an object, got {type(obj).__name__}")
    allowed = (*required, *optional)
    for k in obj:
        if k not in allowed:
            raise GraphError(f"{path}.{k}", f"unknown field; valid fields: {', '.join(allowed)}")
    for k in required:
        if k not in obj:
            raise GraphError(f"{path}.{k}", "missing required field")
    return obj


def _str(obj: Any, path: str) -> str:
    if not isinstance(obj, str) or not obj:
        raise GraphError(path, f"expected a non-empty string, got {obj!r}")
    return obj


def _list(obj: Any, path: str) -> list[Any]:
    if not isinstance(obj, list):
        raise GraphError(path, f"expected a list, got {type(obj).__name__}")
    return obj


def _float(obj: Any, path: str, positive: bool = False) -> float:
    if isinstance(obj, bool) or not isinstance(obj, int | float):
        raise GraphError(path, f"expected a number, got {obj!r}")
    try:
        value = float(obj)
    except OverflowError:
        value = math.inf
    if not math.isfinite(value):
        raise GraphError(path, f"expected a finite number, got {obj!r}")
    if positive and value <= 0:
        raise GraphError(path, f"expected a positive number, got {obj!r}")
    return value


def _vec3(obj: Any, path: str) -> Vec3:
    items = _list(obj, path)
    if len(items) != 3:
        raise GraphError(path, f"expected 3 numbers, got {len(items)}")
    x, y, z = (_float(v, f"{path}[{i}]") for i, v in enumerate(items))
    return (x, y, z)


def _choice(obj: Any, path: str, choices: Iterable[str]) -> Any:
    choices = tuple(choices)
    if obj not in choices:
        raise GraphError(path, f"{obj!r} is not one of: {', '.join(choices)}")
    return obj


def _pair(obj: Any, path: str) -> tuple[str, str]:
    items = _list(obj, path)
    if len(items) != 2:
        raise GraphError(path, f"expected a pair [a, b], got {len(items)} items")
    return (_str(items[0], f"{path}[0]"), _str(items[1], f"{path}[1]"))


def _optional_float(obj: Mapping[str, Any], key: str, path: str) -> float | None:
    return None if obj.get(key) is None else _float(obj[key], f"{path}.{key}", positive=True)


def _parse_graph(data: Any) -> AssemblyGraph:
    top = _keys(data, "$", required=_TOP_KEYS[:4], optional=_TOP_KEYS[4:])
    version = top["schema_version"]
    if version != SCHEMA_VERSION or isinstance(version, bool):
        raise GraphError(
            "schema_version", f"unsupported version {version!r}; this library reads {SCHEMA_VERSION}"
        )

    connectors = []
    for i, c in enumerate(_list(top["connectors"], "connectors")):
        p = f"connectors[{i}]"
        c = _keys(c, p, ("id", "type", "diameter", "length"), ("pitch",))
        ctype = _choice(c["type"], f"{p}.type", CONNECTOR_TYPES)
        connectors.append(
            ConnectorSpec(
                id=_str(c["id"], f"{p}.id"),
                type=ctype,
                diameter=_float(c["diameter"], f"{p}.diameter", positive=True),
                length=_float(c["length"], f"{p}.length", positive=True),
                pitch=_optional_float(c, "pitch", p),
            )
        )

    parts = []
    for i, raw in enumerate(_list(top["parts"], "parts")):
        p = f"parts[{i}]"
        obj = _keys(raw, p, ("id", "name"), ("geometry", "attachments"))
        attachments = []
        for j, a in enumerate(_list(obj.get("attachments", []), f"{p}.attachments")):
            q = f"{p}.attachments[{j}]"
            a = _keys(a, q, ("id", "kind", "position", "normal"), ("diameter", "depth"))
            attachments.append(
                Attachment(
                    id=_str(a["id"], f"{q}.id"),
                    kind=_choice(a["kind"], f"{q}.kind", ATTACHMENT_KINDS),
                    position=_vec3(a["position"], f"{q}.position"),
                    normal=_vec3(a["normal"], f"{q}.normal"),
                    diameter=_optional_float(a, "diameter", q),
                    depth=_optional_float(a, "depth", q),
                )
            )
        geometry = obj.get("geometry")
        parts.append(
            Part(
                id=_str(obj["id"], f"{p}.id"),
                name=_str(obj["name"], f"{p}.name"),
                attachments=tuple(attachments),
                geometry=None if geometry is None else _str(geometry, f"{p}.geometry"),
            )
        )

    assemblies = []
    for i, a in enumerate(_list(top.get("assemblies", []), "assemblies")):
        a = _keys(a, f"assemblies[{i}]", ("id", "name"))
        assemblies.append(
            Assembly(id=_str(a["id"], f"assemblies[{i}].id"), name=_str(a["name"], f"assemblies[{i}].name"))
        )

    composition = tuple(
        _pair(e, f"composition[{i}]") for i, e in enumerate(_list(top.get("composition", []), "composition"))
    )
    equivalence = tuple(
        _pair(e, f"equivalence[{i}]") for i, e in enumerate(_list(top.get("equivalence", []), "equivalence"))
    )

    connections = []
    for i, e in enumerate(_list(top.get("connections", []), "connections")):
        p = f"connections[{i}]"
        e = _keys(e, p, ("nodes", "instances"))
        instances = []
        for j, inst in enumerate(_list(e["instances"], f"{p}.instances")):
            q = f"{p}.instances[{j}]"
            inst = _keys(inst, q, ("id", "type", "attachment_1", "attachment_2"), ("connector",))
            refs = []
            for side in ("attachment_1", "attachment_2"):
                r = _keys(inst[side], f"{q}.{side}", ("part", "point"))
                refs.append(
                    AttachmentRef(_str(r["part"], f"{q}.{side}.part"), _str(r["point"], f"{q}.{side}.point"))
                )
            connector = inst.get("connector")
            instances.append(
                ConnectionInstance(
                    id=_str(inst["id"], f"{q}.id"),
                    type=_choice(inst["type"], f"{q}.type", CONNECTION_TYPES),
                    connector=None if connector is None else _str(connector, f"{q}.connector"),
                    attachment_1=refs[0],
                    attachment_2=refs[1],
                )
            )
        connections.append(ConnectionEdge(nodes=_pair(e["nodes"], f"{p}.nodes"), instances=tuple(instances)))

    return AssemblyGraph(
        name=_str(top["name"], "name"),
        parts=tuple(parts),
        assemblies=tuple(assemblies),
        connectors=tuple(connectors),
        composition=composition,
        equivalence=equivalence,
        connections=tuple(connections),
        schema_version=SCHEMA_VERSION,
    )


# ================================================================================================
# Validation of the semantics (works on dataclasses, so it also checks hand-built graphs).
# ================================================================================================


def _validate(g: AssemblyGraph) -> None:
    _check_ids(g)
    _check_attachments(g)
    _check_connectors(g)
    _check_tree(g)
    _check_equivalence(g)
    _check_connections(g)


def _check_ids(g: AssemblyGraph) -> None:
    seen: dict[str, str] = {}

    def claim(identifier: str, path: str) -> None:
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
            if a.id in ids:
                raise GraphError(f"{path}.id", f"duplicate attachment id {a.id!r} on part {p.id!r}")
            ids.add(a.id)
            if a.kind not in ATTACHMENT_KINDS:
                raise GraphError(f"{path}.kind", f"{a.kind!r} is not one of: {', '.join(ATTACHMENT_KINDS)}")
            values = (*a.position, *a.normal)
            if not all(math.isfinite(v) for v in values):
                raise GraphError(path, "position and normal must be finite (no NaN or inf)")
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
            if not (math.isfinite(v) and v > 0):
                raise GraphError(f"{path}.{key}", f"must be a positive finite number, got {v!r}")
        if c.type == "screw" and (c.pitch is None or not (math.isfinite(c.pitch) and c.pitch > 0)):
            raise GraphError(f"{path}.pitch", "a screw needs a positive pitch (m per turn)")
        if c.type == "dowel" and c.pitch is not None:
            raise GraphError(f"{path}.pitch", "only screws have a pitch")


def _check_tree(g: AssemblyGraph) -> None:
    nodes = set(g.node_ids)
    parts = set(g.part_by_id)
    parent_of: dict[str, str] = {}
    child_count: dict[str, int] = {}
    for i, (parent, child) in enumerate(g.composition):
        for k, n in ((0, parent), (1, child)):
            if n not in nodes:
                raise GraphError(
                    f"composition[{i}][{k}]", f"unknown node {n!r}; valid nodes: {', '.join(sorted(nodes))}"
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
    roots = sorted(n for n in nodes if n not in parent_of)
    if len(roots) != 1:
        raise GraphError("composition", f"the composition must be a tree with one root, found roots {roots}")
    # Every node must reach the root without revisiting a node.
    for n in sorted(nodes):
        seen = {n}
        cur = n
        while cur in parent_of:
            cur = parent_of[cur]
            if cur in seen:
                raise GraphError("composition", f"cycle through {cur!r}")
            seen.add(cur)
    for i, a in enumerate(g.assemblies):
        if child_count.get(a.id, 0) < 2:
            raise GraphError(f"assemblies[{i}]", f"sub-assembly {a.id!r} needs at least two children")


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
                    f"{n!r} is not a part; valid parts: {', '.join(sorted(g.part_by_id))}",
                )
        if a == b:
            raise GraphError(f"equivalence[{i}]", f"part {a!r} is trivially equivalent to itself")
        if not _same_layout(g.part_by_id[a], g.part_by_id[b]):
            raise GraphError(f"equivalence[{i}]", f"parts {a!r} and {b!r} have different attachment layouts")


def _check_connections(g: AssemblyGraph) -> None:
    nodes = set(g.node_ids)
    parent = g.parent
    used: dict[tuple[str, str], str] = {}
    seen_pairs: dict[frozenset[str], int] = {}
    for i, e in enumerate(g.connections):
        p = f"connections[{i}]"
        for k, n in enumerate(e.nodes):
            if n not in nodes:
                raise GraphError(
                    f"{p}.nodes[{k}]", f"unknown node {n!r}; valid nodes: {', '.join(sorted(nodes))}"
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
            _check_instance(g, inst, q, e.nodes, used)
    # Children of every sub-assembly must be joined into one component by connection edges.
    for asm in g.assemblies:
        kids = g.children[asm.id]
        group = {kids[0]}
        changed = True
        while changed:
            changed = False
            for e in g.connections:
                x, y = e.nodes
                if (x in group) != (y in group) and x in kids and y in kids:
                    group |= {x, y}
                    changed = True
        if len(group) != len(kids):
            missing = [k for k in kids if k not in group]
            raise GraphError(
                "connections",
                f"children of {asm.id!r} are not all connected: {missing} are not joined to {kids[0]!r}",
            )


def _check_instance(
    g: AssemblyGraph,
    inst: ConnectionInstance,
    q: str,
    ends: tuple[str, str],
    used: dict[tuple[str, str], str],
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
                f"{path}.part", f"unknown part {ref.part!r}; valid parts: {', '.join(sorted(g.part_by_id))}"
            )
        under = g.leaves(end)
        if ref.part not in under:
            raise GraphError(
                f"{path}.part", f"part {ref.part!r} is not under {end!r}; valid parts: {', '.join(under)}"
            )
        att = part.attachment_by_id.get(ref.point)
        if att is None:
            raise GraphError(
                f"{path}.point",
                f"part {ref.part!r} has no attachment {ref.point!r}; valid: {', '.join(part.attachment_by_id)}",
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


# ================================================================================================
# Operation planning.
# ================================================================================================


@dataclass
class _Group:
    """Children of one sub-assembly joined so far, with the bodies and the latest operations in it."""

    members: set[str]
    bodies: list[str]
    frontier: set[int] = field(default_factory=set)


def _plan_operations(g: AssemblyGraph) -> list[Operation]:
    ops: list[Operation] = []

    def build(node: str) -> _Group:
        kids = g.children.get(node, ())
        if not kids:
            return _Group(members={node}, bodies=[node])
        child_groups = {k: build(k) for k in kids}
        groups: dict[str, _Group] = {}
        for k in kids:
            cg = child_groups[k]
            groups[k] = _Group(members={k}, bodies=list(cg.bodies), frontier=set(cg.frontier))
        edges = [e for e in g.connections if e.nodes[0] in groups and e.nodes[1] in groups]
        done: set[int] = set()
        for ei, edge in enumerate(edges):
            if ei in done:
                continue
            g1, g2 = groups[edge.nodes[0]], groups[edge.nodes[1]]
            if g1 is g2:  # unreachable by construction: a join gathers every edge between its groups
                continue
            fixed, held = (g2, g1) if len(g2.bodies) > len(g1.bodies) else (g1, g2)
            batch = [
                (ej, e) for ej, e in enumerate(edges) if ej not in done and _joins(groups, e, fixed, held)
            ]
            done.update(ej for ej, _ in batch)
            _join(g, node, fixed, held, [e for _, e in batch], ops)
            for m in held.members:
                groups[m] = fixed
            fixed.members |= held.members
        return groups[kids[0]]

    build(g.root)
    return ops


def _joins(groups: dict[str, _Group], edge: ConnectionEdge, fixed: _Group, held: _Group) -> bool:
    a, b = groups[edge.nodes[0]], groups[edge.nodes[1]]
    return (a is fixed and b is held) or (a is held and b is fixed)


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
