"""The graph's vocabulary: its constants, :class:`GraphError`, and the frozen dataclasses of parts,
attachments, connectors, connection edges, joins and operations that an :class:`~.model.AssemblyGraph` is
made of. It imports nothing of the graph package, so the parser, the validator and the planner build on it
and the graph (:mod:`.model`) builds on them."""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from typing import Literal, get_args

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
