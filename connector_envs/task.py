"""Loading a task: its graph plus what the simulator needs (meshes, collision pieces, inertia, poses).

A task folder (``assets/<task>/``, Menagerie style) holds ``task.json``, ``meshes/``, ``collision/``,
``manifest.json`` and a README; the graph lives in ``graphs/<task>.json`` for shipped tasks or beside
``task.json`` as ``graph.json`` for a bring-your-own task.
"""

from __future__ import annotations

import hashlib
import json
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .errors import ConnectorEnvsError
from .geometry import Pose
from .graph import AssemblyGraph, load_graph
from .registry import TASKS, UnknownTaskError
from .resources import assets_dir, graphs_dir

__all__ = [
    "TASKS",
    "CollisionPieces",
    "ConnectorAsset",
    "Inertial",
    "PartAsset",
    "Task",
    "UnknownTaskError",
    "load_task",
]


@dataclass(frozen=True, eq=False)
class CollisionPieces:
    """Convex collision geometry of a part, in its frame (m).

    Attributes:
        boxes: (n, 6) rows ``centre(3), half extents(3)``, axis-aligned.
        cylinders: (n, 8) rows ``centre(3), unit axis(3), radius, half length``.
        convex: vertex arrays (k, 3) of convex pieces.
    """

    boxes: np.ndarray
    cylinders: np.ndarray
    convex: tuple[np.ndarray, ...]

    @staticmethod
    def from_json(data: dict[str, Any]) -> CollisionPieces:
        return CollisionPieces(
            np.asarray(data["boxes"], dtype=float).reshape(-1, 6),
            np.asarray(data["cylinders"], dtype=float).reshape(-1, 8),
            tuple(np.asarray(v, dtype=float) for v in data["convex"]),
        )

    def __len__(self) -> int:
        return len(self.boxes) + len(self.cylinders) + len(self.convex)


@dataclass(frozen=True, eq=False)
class Inertial:
    """Mass (kg), centre of mass (part frame) and full inertia ``ixx iyy izz ixy ixz iyz`` (kg m^2)."""

    mass: float
    com: np.ndarray
    inertia: np.ndarray


@dataclass(frozen=True, eq=False)
class PartAsset:
    """One part as the simulator sees it. ``pose`` is its placement in the assembled product."""

    id: str
    visual: Path
    collision: CollisionPieces
    inertial: Inertial
    pose: Pose
    material: str


@dataclass(frozen=True, eq=False)
class ConnectorAsset:
    """A connector kind: its visual mesh, dimensions and mass (the collision shape follows the spec)."""

    id: str
    visual: Path
    mass: float
    head_diameter: float | None = None
    head_height: float | None = None


@dataclass(frozen=True, eq=False)
class Task:
    """A loadable assembly task."""

    name: str
    title: str
    graph: AssemblyGraph
    folder: Path
    parts: dict[str, PartAsset]
    connectors: dict[str, ConnectorAsset]
    parameters: dict[str, Any]


#: Set to 1 to load task folders whose files no longer match their manifest (while editing assets).
UNVERIFIED_ENV = "CONNECTOR_ENVS_UNVERIFIED_ASSETS"


class TaskIntegrityError(ConnectorEnvsError, ValueError):
    """A task folder's files differ from the sha256 hashes its ``manifest.json`` records."""


def sha256_file(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def file_hashes(folder: Path) -> dict[str, str]:
    """sha256 of every file under ``folder`` but the manifest, by path relative to it."""
    return {
        str(p.relative_to(folder)): sha256_file(p)
        for p in sorted(folder.rglob("*"))
        if p.is_file() and p.name != "manifest.json"
    }


def changed_files(folder: Path, graph_path: Path) -> list[str]:
    """Files of a task folder (and its graph) whose hash differs from ``manifest.json``, or that are
    missing from it or from the folder; empty when there is no manifest."""
    manifest = folder / "manifest.json"
    if not manifest.is_file():
        return []
    recorded = json.loads(manifest.read_text()).get("sha256", {})
    actual = file_hashes(folder)
    graph_key = f"graph:{graph_path.name}"
    if graph_key in recorded:
        actual[graph_key] = sha256_file(graph_path) if graph_path.is_file() else "missing"
    return sorted(k for k in set(recorded) | set(actual) if recorded.get(k) != actual.get(k))


def load_task(name: str | os.PathLike[str], verify: bool = True) -> Task:
    """Load a shipped task by name (see :data:`TASKS`) or a bring-your-own task from its folder.

    ``verify`` checks every file against the folder's ``manifest.json`` (when it has one); set it False,
    or the environment variable ``CONNECTOR_ENVS_UNVERIFIED_ASSETS=1``, while editing assets.

    Raises:
        UnknownTaskError: for a name that is neither a shipped task nor a task folder.
        TaskIntegrityError: a file differs from the manifest (the message names it), or the folder has no
            manifest (``verify`` True).
        TaskFolderError: a part's mass, inertia or collision geometry is not physical (the message names it).
    """
    folder = Path(name)
    if isinstance(name, str) and name in TASKS:
        folder = assets_dir() / name
        graph_path = graphs_dir() / f"{name}.json"
    elif folder.is_dir() and (folder / "task.json").is_file():
        graph_path = folder / "graph.json"
    else:
        raise UnknownTaskError(
            f"unknown task {str(name)!r}; valid tasks: {', '.join(TASKS)} (or a folder with task.json)"
        )
    if verify and os.environ.get(UNVERIFIED_ENV) != "1":
        if not (folder / "manifest.json").is_file():
            raise TaskIntegrityError(
                f"{folder} has no manifest.json, so its files cannot be verified (build it with "
                f"connector_envs.custom.build_custom_task or build_assets.write_manifest, or set {UNVERIFIED_ENV}=1 / "
                "load_task(..., verify=False) for a folder you trust)"
            )
        changed = changed_files(folder, graph_path)
        if changed:
            raise TaskIntegrityError(
                f"{folder}: files differ from manifest.json: {', '.join(changed)} (rebuild the task, or set "
                f"{UNVERIFIED_ENV}=1 / load_task(..., verify=False) while editing it)"
            )
    return _load_folder(folder, load_graph(graph_path))


def _pose(d: dict[str, Any]) -> Pose:
    return Pose(np.asarray(d["R"], dtype=float), np.asarray(d["t"], dtype=float))


class TaskFolderError(ConnectorEnvsError, ValueError):
    """A task folder names a file outside itself (an absolute path, ``..`` or a symlink out)."""


def _inside(folder: Path, relative: str, what: str) -> Path:
    """``folder / relative``, which must resolve (symlinks followed) inside ``folder``."""
    root = folder.resolve()
    target = (folder / relative).resolve()
    if Path(relative).is_absolute() or not target.is_relative_to(root):
        raise TaskFolderError(f"{folder}/task.json: {what} {relative!r} is outside the task folder")
    return target


#: The largest coordinate (m) a part's collision geometry may have: a piece of furniture, not a planet.
MAX_EXTENT = 10.0


def _physical(folder: Path, pid: str, inertial: Inertial, collision: CollisionPieces) -> None:
    """Refuse a part whose mass is not positive and finite, whose inertia or centre of mass is not finite (or
    the inertia negative), or whose collision geometry is not finite within :data:`MAX_EXTENT`."""
    where = f"{folder}/task.json: part {pid!r}"
    if not (np.isfinite(inertial.mass) and inertial.mass > 0):
        raise TaskFolderError(f"{where} has mass {inertial.mass!r}; a mass is positive and finite")
    if not (np.all(np.isfinite(inertial.com)) and np.all(np.isfinite(inertial.inertia))):
        raise TaskFolderError(f"{where}: its centre of mass or inertia is not finite")
    if np.any(np.asarray(inertial.inertia)[:3] < 0):
        raise TaskFolderError(f"{where}: its inertia has a negative moment")
    for kind, values in (
        ("boxes", collision.boxes),
        ("cylinders", collision.cylinders),
        *(("convex", v) for v in collision.convex),
    ):
        v = np.asarray(values, dtype=float)
        if v.size and not (np.all(np.isfinite(v)) and np.abs(v).max() <= MAX_EXTENT):
            raise TaskFolderError(
                f"{where}: collision {kind} not finite within {MAX_EXTENT:g} m (largest {np.abs(v).max():.3g})"
            )


def _load_folder(folder: Path, graph: AssemblyGraph) -> Task:
    meta = json.loads((folder / "task.json").read_text())
    parts = {}
    for pid, p in meta["parts"].items():
        inertial = p["inertial"]
        part_inertial = Inertial(
            float(inertial["mass"]),
            np.asarray(inertial["com"], dtype=float),
            np.asarray(inertial["inertia"], dtype=float),
        )
        collision = CollisionPieces.from_json(
            json.loads(_inside(folder, p["collision"], f"parts.{pid}.collision").read_text())
        )
        _physical(folder, pid, part_inertial, collision)
        parts[pid] = PartAsset(
            id=pid,
            visual=_inside(folder, p["visual"], f"parts.{pid}.visual"),
            collision=collision,
            inertial=part_inertial,
            pose=_pose(p["pose"]),
            material=p.get("material", "wood"),
        )
    missing = sorted(set(graph.part_by_id) - set(parts))
    if missing:
        raise ValueError(f"{folder}/task.json lacks parts {missing} that the graph names")
    connectors = {
        cid: ConnectorAsset(
            cid,
            _inside(folder, c["visual"], f"connectors.{cid}.visual"),
            c["mass"],
            c.get("head_diameter"),
            c.get("head_height"),
        )
        for cid, c in meta.get("connectors", {}).items()
    }
    return Task(meta["name"], meta["title"], graph, folder, parts, connectors, meta.get("parameters", {}))
