"""The package's imports follow its layers (docs/design-notes.md): each layer imports only layers below
it, and nothing that runs a simulation imports the build-time asset generator."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).parent.parent / "connector_envs"

#: Bottom to top; a module belongs to the layer that names its top-level module or sub-package.
LAYERS: list[tuple[str, set[str]]] = [
    ("geometry", {"geometry", "resources", "contract"}),
    ("graph", {"graph"}),
    ("alignment", {"alignment", "registry"}),
    ("task", {"task"}),
    ("assets", {"parts", "tasks", "build_assets", "custom"}),
    (
        "simulation",
        {
            "spec",
            "scene",
            "model",
            "gripper",
            "arm",
            "mechanics",
            "planning",
            "rewards",
            "config",
            "protocol",
            "faults",
            "cameras",
            "env",
        },
    ),
    ("strategies", {"strategies"}),
    ("benchmark", {"benchmark"}),
    ("rl", {"rl"}),
    (
        "apps",
        {
            "extraction",
            "render",
            "plotting",
            "export",
            "dm",
            "collect",
            "demo",
            "cli",
            "__main__",
            "__init__",
        },
    ),
]
#: Layers that must not import the asset generator although it lies below them.
NO_ASSETS = {"simulation", "strategies", "benchmark", "rl"}
RANK = {name: i for i, (name, _) in enumerate(LAYERS)}
LAYER_OF = {module: name for name, modules in LAYERS for module in modules}


def _imports(path: Path, package: Path) -> list[tuple[int, str]]:
    """(line, top-level project module) of every import in a file, lazy ones inside functions too."""
    where = list(path.relative_to(package).parts[:-1])  # sub-package folders below connector_envs
    out = []
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.level:
            base = ["connector_envs", *where[: len(where) - (node.level - 1)]]
            names = (
                [".".join([*base, node.module])]
                if node.module
                else [".".join([*base, a.name]) for a in node.names]
            )
        elif isinstance(node, ast.ImportFrom):
            names = [node.module or ""]
        elif isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        else:
            continue
        for name in names:
            parts = name.split(".")
            if parts[0] == "connector_envs":
                out.append((node.lineno, parts[1] if len(parts) > 1 else "__init__"))
    return out


def _violations(package: Path = PACKAGE) -> list[str]:
    bad = []
    for path in sorted(package.rglob("*.py")):
        rel = path.relative_to(package)
        here = rel.parts[0].removesuffix(".py")
        layer = LAYER_OF.get(here)
        if layer is None:
            bad.append(f"{rel}: module {here!r} is in no layer")
            continue
        for line, target in _imports(path, package):
            other = LAYER_OF.get(target)
            if target == here:
                continue
            if other is None:
                bad.append(f"{rel}:{line}: imports {target!r}, which is in no layer")
            elif RANK[other] > RANK[layer] or (other == "assets" and layer in NO_ASSETS):
                bad.append(f"{rel}:{line}: {layer} imports {target} ({other})")
    return bad


def test_imports_follow_the_layers():
    assert _violations() == []


def test_the_layer_check_catches_an_import_against_the_flow(tmp_path):
    # positive control: the simulation importing the generator, the geometry (lazily) importing the env
    (tmp_path / "env.py").write_text("from .parts import Box\n")
    (tmp_path / "geometry.py").write_text("def f():\n    from .env import AssemblyEnv\n")
    (tmp_path / "graph.py").write_text("from . import geometry\n")
    (tmp_path / "strategies").mkdir()
    (tmp_path / "strategies" / "base.py").write_text(
        "from ..benchmark import run_trial\nfrom .search import x\n"
    )
    found = _violations(tmp_path)
    assert "env.py:1: simulation imports parts (assets)" in found
    assert "geometry.py:2: geometry imports env (simulation)" in found
    assert "strategies/base.py:1: strategies imports benchmark (benchmark)" in found
    assert len(found) == 3  # graph -> geometry and strategies -> strategies are fine


@pytest.mark.parametrize("module", sorted({m for _, mods in LAYERS for m in mods} - {"__main__", "__init__"}))
def test_every_layer_module_exists(module):
    assert (PACKAGE / f"{module}.py").is_file() or (PACKAGE / module / "__init__.py").is_file()
