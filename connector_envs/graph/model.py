"""The graph's data model: frozen dataclasses for parts, attachments, connectors, connection edges,
joins and operations, the :class:`AssemblyGraph` with its lookups, and :class:`GraphError`."""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from typing import Any, Literal, get_args

from ..errors import ConnectorEnvsError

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


class GraphError(ConnectorEnvsError, ValueError):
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


#: Short names of the connection types and verbs of the stages, for one-line descriptions.
TYPE_ABBREV = {"mortise_tenon": "MT", "dowel": "dowel", "screw": "screw"}
STAGE_VERB = {"connector_insertion": "insert", "insertion": "insert", "fastening": "drive"}


def describe_operation(op: Operation) -> str:
    """A one-line human description of an operation, numbered from 0 as ``operation=k`` and every table
    count, e.g. ``op 3: insert leg_b onto rail (dowel)``."""
    held = ", ".join(op.held) if len(op.held) <= 2 else f"{op.held[0]} +{len(op.held) - 1}"
    onto = {"connector_insertion": "into", "insertion": "onto", "fastening": "into"}[op.stage]
    target = ", ".join(sorted({a.part for a, _ in op.pairs}))
    return f"op {op.index}: {STAGE_VERB[op.stage]} {held} {onto} {target} ({TYPE_ABBREV[op.type]})"


@dataclass(frozen=True)
class Join:
    """Two components of a sub-assembly becoming one, through every connection edge between them (an
    assembly *step* of the extraction benchmark); it yields one or more operations.

    Attributes:
        index: Position in :meth:`AssemblyGraph.joins`.
        node: The sub-assembly whose children it joins.
        fixed: Bodies of the fixed component when the join starts (parts and connector instances).
        held: Bodies of the held component.
        instances: Ids of the connection instances it makes, in file order.
        operations: Indices of its operations in :meth:`AssemblyGraph.operations`.
    """

    index: int
    node: str
    fixed: tuple[str, ...]
    held: tuple[str, ...]
    instances: tuple[str, ...]
    operations: tuple[int, ...]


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
        out: list[str] = []
        stack = [node]
        while stack:  # iterative: a composition may be deeper than Python's recursion limit
            n = stack.pop()
            kids = self.children.get(n, ())
            if kids:
                stack.extend(reversed(kids))
            else:
                out.append(n)
        return tuple(out)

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
        from .validate import validate_graph

        validate_graph(self)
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

    def joins(self) -> tuple[Join, ...]:
        """The joins behind :meth:`operations`, in order: which two components each makes one, with which
        connection instances, through which operations (a join of screws alone, which clamps its
        components as a fixture, has only fastenings)."""
        return self._plan[1]

    @property
    def _operations(self) -> tuple[Operation, ...]:
        return self._plan[0]

    @cached_property
    def _plan(self) -> tuple[tuple[Operation, ...], tuple[Join, ...]]:
        from .plan import plan_operations

        return plan_operations(self)

    # ---- JSON --------------------------------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        """The graph as JSON-compatible data; :func:`load_graph` of it gives back an equal graph."""
        from .parse import graph_to_dict

        return graph_to_dict(self)

    def to_json(self, indent: int | None = 2) -> str:
        """The graph as JSON text (see :meth:`to_dict`)."""
        return json.dumps(self.to_dict(), indent=indent)

    @classmethod
    def from_json(cls, text: str) -> AssemblyGraph:
        """Parse and validate JSON text (the text itself, never a file path: see :func:`load_graph`)."""
        from .parse import load_graph, parse_json

        data = parse_json(text)
        if not isinstance(data, dict):
            raise GraphError("$", f"a graph is a JSON object, got {type(data).__name__}")
        return load_graph(data)

    def save(self, path: str | os.PathLike[str]) -> None:
        Path(path).write_text(self.to_json() + "\n")
