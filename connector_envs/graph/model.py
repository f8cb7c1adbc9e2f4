"""The assembly graph: :class:`AssemblyGraph` (its parts, connectors, composition and connections, with
their lookups, its validation, planning and JSON form) and :func:`load_graph`. The vocabulary it is made of
is :mod:`.schema`'s (re-exported here); the rules are :mod:`.validate`'s, the planner :mod:`.plan`'s and the
JSON reading :mod:`.parse`'s, none of which imports this module at run time.
"""

from __future__ import annotations

import json
import os
from collections.abc import Mapping
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from typing import Any

from .parse import graph_fields, graph_to_dict, parse_json, read_graph_data
from .plan import plan_operations
from .schema import (
    ATTACHMENT_KINDS,
    CONNECTION_TYPES,
    CONNECTOR_TYPES,
    KIND_PAIRS,
    LAYOUT_TOLERANCE,
    SCHEMA_VERSION,
    STAGE_VERB,
    TYPE_ABBREV,
    UNIT_TOLERANCE,
    Assembly,
    Attachment,
    AttachmentKind,
    AttachmentRef,
    ConnectionEdge,
    ConnectionInstance,
    ConnectionType,
    ConnectorSpec,
    ConnectorType,
    GraphError,
    Join,
    Operation,
    Part,
    Stage,
    Vec3,
    describe_operation,
)
from .validate import validate_graph

__all__ = [
    "ATTACHMENT_KINDS",
    "CONNECTION_TYPES",
    "CONNECTOR_TYPES",
    "KIND_PAIRS",
    "LAYOUT_TOLERANCE",
    "SCHEMA_VERSION",
    "STAGE_VERB",
    "TYPE_ABBREV",
    "UNIT_TOLERANCE",
    "Assembly",
    "AssemblyGraph",
    "Attachment",
    "AttachmentKind",
    "AttachmentRef",
    "ConnectionEdge",
    "ConnectionInstance",
    "ConnectionType",
    "ConnectorSpec",
    "ConnectorType",
    "GraphError",
    "Join",
    "Operation",
    "Part",
    "Stage",
    "Vec3",
    "describe_operation",
    "load_graph",
]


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
    def connector_by_id(self) -> dict[str, ConnectorSpec]:
        return {c.id: c for c in self.connectors}

    @cached_property
    def instance_by_id(self) -> dict[str, ConnectionInstance]:
        return {i.id: i for e in self.connections for i in e.instances}

    def connector_of(self, instance: str) -> ConnectorSpec:
        """The connector (dowel, screw) a connection instance or connector body ``instance`` uses.

        Raises:
            GraphError: the instance uses none (a mortise-tenon joint), naming it.
        """
        connector = self.instance_by_id[instance].connector
        if connector is None:
            raise GraphError(f"$.connections[{instance}]", "is a joint without a connector")
        return self.connector_by_id[connector]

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
        return plan_operations(self)

    # ---- JSON --------------------------------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        """The graph as JSON-compatible data; :func:`load_graph` of it gives back an equal graph."""
        return graph_to_dict(self)

    def to_json(self, indent: int | None = 2) -> str:
        """The graph as JSON text (see :meth:`to_dict`)."""
        return json.dumps(self.to_dict(), indent=indent)

    @classmethod
    def from_json(cls, text: str) -> AssemblyGraph:
        """Parse and validate JSON text (the text itself, never a file path: see :func:`load_graph`)."""
        data = parse_json(text)
        if not isinstance(data, dict):
            raise GraphError("$", f"a graph is a JSON object, got {type(data).__name__}")
        return load_graph(data)

    def save(self, path: str | os.PathLike[str]) -> None:
        Path(path).write_text(self.to_json() + "\n")


def load_graph(source: str | os.PathLike[str] | Mapping[str, Any]) -> AssemblyGraph:
    """Load and validate an assembly graph from a JSON file path or already-parsed JSON data.

    Raises:
        GraphError: on any malformed or inconsistent content (never a partially loaded graph).
        FileNotFoundError: if a path does not exist.
    """
    return AssemblyGraph(**graph_fields(read_graph_data(source))).validate()
