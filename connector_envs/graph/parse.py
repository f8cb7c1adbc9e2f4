"""JSON <-> dataclasses: :func:`load_graph` parses and validates in one go and never returns a half-valid
graph; every check names the JSON path of the offending field."""

from __future__ import annotations

import json
import math
import os
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from .schema import (
    ATTACHMENT_KINDS,
    CONNECTION_TYPES,
    CONNECTOR_TYPES,
    SCHEMA_VERSION,
    Assembly,
    Attachment,
    AttachmentRef,
    ConnectionEdge,
    ConnectionInstance,
    ConnectorSpec,
    GraphError,
    Part,
    Vec3,
)

if TYPE_CHECKING:
    from .model import AssemblyGraph


def read_graph_data(source: str | os.PathLike[str] | Mapping[str, Any]) -> Any:
    """The JSON data of a graph: read (within :data:`MAX_GRAPH_BYTES`) and parsed from a file path, or
    ``source`` itself when it is already parsed data.

    Raises:
        GraphError: the file is too large, not UTF-8 or not JSON.
        FileNotFoundError: if a path does not exist.
    """
    if isinstance(source, Mapping):
        return source
    if not isinstance(source, str | os.PathLike):
        raise TypeError(f"load_graph takes a path or parsed JSON data, got {type(source).__name__}")
    path = Path(source)
    if path.is_file() and path.stat().st_size > MAX_GRAPH_BYTES:
        raise GraphError("$", f"{source} is {path.stat().st_size} bytes: at most {MAX_GRAPH_BYTES} are read")
    with path.open("rb") as f:  # at most the limit, whatever the file (a device such as /dev/zero too)
        raw = f.read(MAX_GRAPH_BYTES + 1)
    if len(raw) > MAX_GRAPH_BYTES:
        raise GraphError("$", f"{source} is larger than {MAX_GRAPH_BYTES} bytes: at most that many are read")
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise GraphError("$", f"{source} is not UTF-8 text ({exc.reason} at byte {exc.start})") from exc
    return parse_json(text, str(source))


MAX_GRAPH_BYTES = 64 * 2**20


def parse_json(text: str, what: str = "the text") -> Any:
    """JSON text as data; :class:`GraphError` for text that is not JSON or nests too deeply to parse."""
    try:
        return json.loads(text)
    except json.JSONDecodeError as exc:
        raise GraphError("$", f"{what} is not valid JSON: {exc}") from exc
    except ValueError as exc:  # an integer of more digits than Python converts (4 300)
        raise GraphError("$", f"{what} holds a number too long to be one of a graph's ({exc})") from exc
    except RecursionError as exc:
        raise GraphError("$", f"{what} nests too deeply to be a graph") from exc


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


def graph_fields(data: Any) -> dict[str, Any]:
    """The fields of an :class:`~.model.AssemblyGraph` (its constructor's arguments) from a graph's JSON
    data, every value checked for its type and range (the graph's rules are :mod:`.validate`'s).

    Raises:
        GraphError: the data is not a graph of this schema (the path of the first bad value).
    """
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

    return dict(
        name=_str(top["name"], "name"),
        parts=tuple(parts),
        assemblies=tuple(assemblies),
        connectors=tuple(connectors),
        composition=composition,
        equivalence=equivalence,
        connections=tuple(connections),
        schema_version=SCHEMA_VERSION,
    )


def graph_to_dict(g: AssemblyGraph) -> dict[str, Any]:
    """The graph as JSON-compatible data; :func:`load_graph` of it gives back an equal graph."""
    return {
        "schema_version": g.schema_version,
        "name": g.name,
        "connectors": [_drop_none(vars(c)) for c in g.connectors],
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
            for p in g.parts
        ],
        "assemblies": [vars(a).copy() for a in g.assemblies],
        "composition": [list(e) for e in g.composition],
        "equivalence": [list(e) for e in g.equivalence],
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
            for e in g.connections
        ],
    }


def _drop_none(d: Mapping[str, Any]) -> dict[str, Any]:
    return {k: v for k, v in d.items() if v is not None and not k.startswith("_")}
