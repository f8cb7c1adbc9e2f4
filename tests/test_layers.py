"""The package's imports follow its layers (docs/design-notes.md): each layer imports only layers below
it, and nothing that runs a simulation imports the build-time asset generator."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).parent.parent / "connector_envs"

#: Bottom to top; a module belongs to the layer that names its top-level module or sub-package.
LAYERS: list[tuple[str, set[str]]] = [
    ("errors", {"errors"}),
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
            "welds",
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


def _type_checking_only(tree: ast.Module) -> set[int]:
    """The ids of the nodes inside ``if TYPE_CHECKING:`` blocks: imports for annotations, never run."""
    inside: set[int] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If) and (
            (isinstance(node.test, ast.Name) and node.test.id == "TYPE_CHECKING")
            or (isinstance(node.test, ast.Attribute) and node.test.attr == "TYPE_CHECKING")
        ):
            inside |= {id(n) for stmt in node.body for n in ast.walk(stmt)}
    return inside


def _module_imports(path: Path, package: Path) -> set[Path]:
    """The project modules (files) a file imports when it runs: lazy imports inside functions too, not the
    annotation-only imports of an ``if TYPE_CHECKING:`` block."""
    where = list(path.relative_to(package).parts[:-1])
    found = set()
    tree = ast.parse(path.read_text())
    annotations_only = _type_checking_only(tree)
    for node in ast.walk(tree):
        if id(node) in annotations_only:
            continue
        if isinstance(node, ast.ImportFrom) and node.level:
            base = where[: len(where) - (node.level - 1)]
            names = (
                [[*base, *node.module.split("."), a.name] for a in node.names]
                if node.module
                else [[*base, a.name] for a in node.names]
            )
        elif isinstance(node, ast.ImportFrom) and (node.module or "").startswith("connector_envs"):
            names = [[*node.module.split(".")[1:], a.name] for a in node.names]  # type: ignore[union-attr]
        elif isinstance(node, ast.Import):
            names = [a.name.split(".")[1:] for a in node.names if a.name.split(".")[0] == "connector_envs"]
        else:
            continue
        for parts in names:  # the longest prefix that is a module: `from .x import y` is x, or x/y.py
            for n in range(len(parts), 0, -1):
                file, init = (
                    package.joinpath(*parts[:n]).with_suffix(".py"),
                    package.joinpath(*parts[:n], "__init__.py"),
                )
                if file.is_file() or init.is_file():
                    found.add(file if file.is_file() else init)
                    break
    return found


def _shortest_path(edges: dict[Path, list[Path]], start: Path, goal: Path) -> list[Path] | None:
    paths, seen = [[start]], {start}
    while paths:
        path = paths.pop(0)
        if path[-1] == goal:
            return path
        for nxt in edges[path[-1]]:
            if nxt not in seen:
                seen.add(nxt)
                paths.append([*path, nxt])
    return None


def _cycles(package: Path = PACKAGE) -> list[str]:
    """Import cycles among the modules of one folder (a package's ``__init__`` re-exporting its modules is
    not one): for each module and each module of its folder it imports, the shortest way back, as
    ``a.py -> b.py -> a.py`` from the cycle's first module in sorted order (each cycle once)."""
    modules = [p for p in sorted(package.rglob("*.py")) if p.name != "__init__.py"]
    edges = {
        m: sorted(
            t
            for t in _module_imports(m, package)
            if t.parent == m.parent and t.name != "__init__.py" and t != m
        )
        for m in modules
    }
    found = []
    for start in modules:
        for nxt in edges[start]:
            back = _shortest_path(edges, nxt, start)
            if back is not None and min(back) == start:
                found.append(" -> ".join(str(p.relative_to(package)) for p in [start, *back]))
    return sorted(set(found))


def test_no_module_imports_one_that_imports_it_back():
    assert _cycles() == []


def test_the_cycle_check_catches_direct_lazy_and_longer_cycles(tmp_path):
    # positive control: a pair (one side lazy), a three-cycle in a sub-package; imports across folders and
    # a package's __init__ re-exporting its module are no cycle
    (tmp_path / "a.py").write_text("from .b import x\n")
    (tmp_path / "b.py").write_text("def f():\n    from . import a\n")
    (tmp_path / "c.py").write_text("from .a import y\nfrom .sub import p\n")
    (tmp_path / "sub").mkdir()
    (tmp_path / "sub" / "__init__.py").write_text("from .p import q\n")
    (tmp_path / "sub" / "p.py").write_text("from .q import r\nfrom .. import c\nfrom . import s\n")
    (tmp_path / "sub" / "q.py").write_text("import connector_envs.sub.s\n")
    (tmp_path / "sub" / "s.py").write_text("from connector_envs.sub.p import z\n")
    # an import for annotations only is no cycle: the validator naming the graph's type
    (tmp_path / "d.py").write_text("from .e import f\n")
    (tmp_path / "e.py").write_text(
        "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from .d import G\n"
    )
    assert _cycles(tmp_path) == [
        "a.py -> b.py -> a.py",
        "sub/p.py -> sub/q.py -> sub/s.py -> sub/p.py",
        "sub/p.py -> sub/s.py -> sub/p.py",
    ]


@pytest.mark.parametrize("module", sorted({m for _, mods in LAYERS for m in mods} - {"__main__", "__init__"}))
def test_every_layer_module_exists(module):
    assert (PACKAGE / f"{module}.py").is_file() or (PACKAGE / module / "__init__.py").is_file()
