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

The package follows the representation's layers: :mod:`.model` (the dataclasses), :mod:`.parse` (JSON),
:mod:`.validate` (the rules) and :mod:`.plan` (operations and joins).
"""

from .model import (
    ATTACHMENT_KINDS,
    CONNECTION_TYPES,
    CONNECTOR_TYPES,
    KIND_PAIRS,
    SCHEMA_VERSION,
    Assembly,
    AssemblyGraph,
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
    load_graph,
)
from .parse import graph_to_dict
from .validate import validate_graph

__all__ = [
    "ATTACHMENT_KINDS",
    "CONNECTION_TYPES",
    "CONNECTOR_TYPES",
    "KIND_PAIRS",
    "SCHEMA_VERSION",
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
    "graph_to_dict",
    "load_graph",
    "validate_graph",
]
