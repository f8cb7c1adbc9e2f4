"""Writes task folders: meshes, collision pieces, inertia, ``task.json``, README and a sha256 manifest.

``connector-envs build-assets`` regenerates the four shipped tasks from ``connector_envs/tasks/*.py``
(deterministic; the outputs are committed so users never run it). ``--check`` rebuilds into a temporary
folder and compares every file hash with the committed manifests.
"""

from __future__ import annotations

import json
import shutil
import tempfile
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .geometry import Pose, rod_vertices
from .graph import AssemblyGraph, ConnectorSpec
from .parts import Box, ConvexPiece, Cylinder
from .registry import TASK_INFO
from .resources import assets_dir, graphs_dir
from .task import changed_files, file_hashes, sha256_file
from .tasks.builder import BOTTOM_GAP, CLEARANCE, SCREW_HEAD, TaskDefinition

#: Densities (kg/m^3) by material.
DENSITY = {"wood": 600.0, "abs": 1050.0, "steel": 7850.0, "beech": 700.0}
GENERATOR = "connector_envs.build_assets"
DIGITS = 10


@dataclass
class PartOutput:
    """What the writer needs of one part, whatever produced it."""

    id: str
    name: str
    visual: Any  # trimesh.Trimesh
    boxes: list[Box]
    convex: list[ConvexPiece]
    cylinders: list[Cylinder]
    pose: Pose  # in the assembled product
    material: str


def _q(x: Any) -> Any:
    """Round floats to ``DIGITS`` significant digits (recursively) so files are stable and readable."""
    if isinstance(x, float | np.floating):
        return float(f"{float(x):.{DIGITS}g}") + 0.0
    if isinstance(x, np.ndarray):
        return _q(x.tolist())
    if isinstance(x, list | tuple):
        return [_q(v) for v in x]
    if isinstance(x, dict):
        return {k: _q(v) for k, v in x.items()}
    return x


def _dump(path: Path, data: Any) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(_q(data), indent=1, sort_keys=False) + "\n")


def _export_obj(mesh: Any, path: Path) -> None:
    import trimesh

    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(
        trimesh.exchange.obj.export_obj(
            mesh, include_normals=False, include_color=False, include_texture=False, digits=8, header=None
        )
    )


def connector_mesh(spec: ConnectorSpec):  # -> trimesh.Trimesh
    """Visual mesh of a connector: a dowel centred on its frame (axis z); a screw with its head's underside
    at z = 0, shank along -z."""
    import trimesh

    if spec.type == "dowel":
        return trimesh.convex.convex_hull(
            rod_vertices(spec.diameter, -spec.length / 2, spec.length / 2, True, True, 32)
        )
    hd, hh = SCREW_HEAD[0] * spec.diameter, SCREW_HEAD[1] * spec.diameter
    shank = trimesh.convex.convex_hull(rod_vertices(spec.diameter, -spec.length, 0.0, True, False, 24))
    head = trimesh.creation.cylinder(radius=hd / 2, height=hh, sections=24)
    head.apply_translation([0, 0, hh / 2])
    return trimesh.util.concatenate([shank, head])


def connector_mass(spec: ConnectorSpec) -> float:
    volume = np.pi * (spec.diameter / 2) ** 2 * spec.length
    if spec.type == "screw":
        volume += np.pi * (SCREW_HEAD[0] * spec.diameter / 2) ** 2 * SCREW_HEAD[1] * spec.diameter
        return float(volume * DENSITY["steel"])
    return float(volume * DENSITY["beech"])


def write_task_folder(
    folder: Path,
    name: str,
    title: str,
    graph: AssemblyGraph,
    parts: Iterable[PartOutput],
    parameters: Mapping[str, Any],
    readme: str,
    graph_path: Path,
) -> None:
    """Write one task folder (and its graph JSON at ``graph_path``) from scratch."""
    if folder.exists():
        shutil.rmtree(folder)
    folder.mkdir(parents=True)
    graph_path.parent.mkdir(parents=True, exist_ok=True)
    graph_path.write_text(graph.to_json() + "\n")
    meta_parts: dict[str, Any] = {}
    for p in parts:
        _export_obj(p.visual, folder / "meshes" / f"{p.id}.obj")
        _dump(
            folder / "collision" / f"{p.id}.json",
            {
                "boxes": [[*b.center, *(np.asarray(b.size) / 2)] for b in p.boxes],
                "cylinders": [[*c.center, *c.axis, c.radius, c.half_length] for c in p.cylinders],
                "convex": [list(piece.vertices) for piece in p.convex],
            },
        )
        mesh = p.visual.copy()
        mesh.density = DENSITY[p.material]
        props = mesh.mass_properties
        inertia = props["inertia"]
        meta_parts[p.id] = {
            "name": p.name,
            "visual": f"meshes/{p.id}.obj",
            "collision": f"collision/{p.id}.json",
            "material": p.material,
            "inertial": {
                "mass": props["mass"],
                "com": props["center_mass"],
                "inertia": [
                    inertia[0, 0],
                    inertia[1, 1],
                    inertia[2, 2],
                    inertia[0, 1],
                    inertia[0, 2],
                    inertia[1, 2],
                ],
            },
            "pose": {"R": p.pose.R, "t": p.pose.t},
        }
    connectors: dict[str, Any] = {}
    for spec in graph.connectors:
        _export_obj(connector_mesh(spec), folder / "meshes" / f"{spec.id}.obj")
        entry: dict[str, Any] = {"visual": f"meshes/{spec.id}.obj", "mass": connector_mass(spec)}
        if spec.type == "screw":
            entry |= {
                "head_diameter": SCREW_HEAD[0] * spec.diameter,
                "head_height": SCREW_HEAD[1] * spec.diameter,
            }
        connectors[spec.id] = entry
    _dump(
        folder / "task.json",
        {
            "name": name,
            "title": title,
            "parts": meta_parts,
            "connectors": connectors,
            "parameters": dict(parameters),
        },
    )
    (folder / "README.md").write_text(readme)
    write_manifest(folder, graph_path)


def write_manifest(folder: Path, graph_path: Path) -> dict[str, str]:
    hashes = file_hashes(folder)
    hashes[f"graph:{graph_path.name}"] = sha256_file(graph_path)
    _dump(folder / "manifest.json", {"generator": GENERATOR, "sha256": hashes})
    return hashes


# ---- the shipped tasks --------------------------------------------------------------------------------


def task_definitions() -> dict[str, TaskDefinition]:
    """The shipped tasks' definitions, built by their modules in :mod:`connector_envs.tasks`."""
    import importlib

    modules = [importlib.import_module(f".tasks.{t.builder}", __package__) for t in TASK_INFO.values()]
    return {d.name: d for d in (m.build() for m in modules)}


def _readme(d: TaskDefinition, outputs: list[PartOutput]) -> str:
    from collections import Counter

    ops = d.graph.operations()
    counts = Counter(o.type for o in ops)
    lines = [
        f"# {d.title} (`{d.name}`)",
        "",
        d.description,
        "",
        "Generated by `connector-envs build-assets` from `connector_envs/tasks/"
        f"{d.name}.py`; do not edit by hand. Every attachment point is computed from the same parameters as",
        "the geometry, at the joint's position in the assembled configuration.",
        "",
        f"- parts: {len(d.graph.parts)}; steps (connection operations): {len(ops)} "
        f"({', '.join(f'{k} {v}' for k, v in sorted(counts.items()))})",
        f"- connectors: {', '.join(f'{c.id} ({c.type})' for c in d.graph.connectors) or 'none'}",
        f"- equivalent parts: {', '.join(' = '.join(e) for e in d.graph.equivalence) or 'none'}",
        "",
        "## Parts",
        "",
        "| part | name | size (mm) | mass (g) | attachments | collision pieces |",
        "|---|---|---|---|---|---|",
    ]
    for p in outputs:
        ext = p.visual.bounding_box.extents * 1000
        mesh = p.visual.copy()
        mesh.density = DENSITY[p.material]
        n_att = len(d.graph.part_by_id[p.id].attachments)
        n_col = len(p.boxes) + len(p.convex) + len(p.cylinders)
        lines.append(
            f"| `{p.id}` | {p.name} | {ext[0]:.1f} x {ext[1]:.1f} x {ext[2]:.1f} | "
            f"{mesh.mass * 1000:.1f} | {n_att} | {n_col} |"
        )
    lines += [
        "",
        "## Clearances (per side)",
        "",
        *[f"- {k}: {v * 1000:.2f} mm" for k, v in CLEARANCE.items()],
        f"- blind holes are {BOTTOM_GAP * 1000:.1f} mm deeper than what goes into them",
        "",
        "## Parameters",
        "",
        "```json",
        json.dumps(_q(d.parameters), indent=1),
        "```",
        "",
        "## Files",
        "",
        "- `task.json`: per part the visual mesh, collision pieces, inertia and assembled pose; connectors",
        "- `meshes/`: visual meshes (OBJ, metres) with the real holes, mortises, pegs and studs",
        "- `collision/`: exact convex pieces (boxes, cylinders, sector prisms around round holes)",
        "- `manifest.json`: sha256 of every file and of the graph",
        "",
    ]
    return "\n".join(lines)


def part_outputs(d: TaskDefinition) -> list[PartOutput]:
    out = []
    material = TASK_INFO[d.name].material if d.name in TASK_INFO else "wood"
    for p in d.parts.values():
        boxes, convex, cylinders = p.geometry.collision()
        out.append(
            PartOutput(
                p.id,
                p.name,
                p.geometry.visual_mesh(),
                boxes,
                convex,
                cylinders,
                p.pose,
                material,
            )
        )
    return out


def build_all(
    names: Iterable[str] | None = None,
    assets: Path | None = None,
    graphs: Path | None = None,
    progress: bool = True,
) -> list[str]:
    """Regenerate the shipped tasks; returns the names written."""
    from tqdm import tqdm

    assets, graphs = assets or assets_dir(), graphs or graphs_dir()
    defs = task_definitions()
    wanted = list(names or defs)
    unknown = sorted(set(wanted) - set(defs))
    if unknown:
        raise KeyError(f"unknown tasks {unknown}; valid tasks: {', '.join(defs)}")
    for name in tqdm(wanted, desc="build-assets", disable=not progress):
        d = defs[name]
        outputs = part_outputs(d)
        write_task_folder(
            assets / name,
            d.name,
            d.title,
            d.graph,
            outputs,
            d.parameters,
            _readme(d, outputs),
            graphs / f"{name}.json",
        )
    return wanted


def check(names: Iterable[str] | None = None) -> dict[str, list[str]]:
    """Rebuild into a temporary folder; per task, the files whose hash differs from the committed manifest,
    and the committed files on disk that differ from it (``on disk: PATH``)."""
    diffs: dict[str, list[str]] = {}
    with tempfile.TemporaryDirectory() as tmp:
        written = build_all(names, Path(tmp) / "assets", Path(tmp) / "graphs", progress=False)
        for name in written:
            committed = assets_dir() / name / "manifest.json"
            old = json.loads(committed.read_text())["sha256"] if committed.exists() else {}
            new = json.loads((Path(tmp) / "assets" / name / "manifest.json").read_text())["sha256"]
            diffs[name] = sorted(k for k in set(old) | set(new) if old.get(k) != new.get(k))
            on_disk = changed_files(assets_dir() / name, graphs_dir() / f"{name}.json")
            diffs[name] += [f"on disk: {k}" for k in on_disk]
    return diffs
