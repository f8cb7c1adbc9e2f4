"""Every module of the package is in README's "What is where" and in the layer table of
docs/design-notes.md, and that table is the one ``tests/test_layers.py`` enforces.

A module is what the layer rule counts: a top-level ``.py`` file of ``connector_envs/`` (``__init__`` and
``__main__`` included) or a sub-package (a folder with ``__init__.py``). A sub-package's members live in its
room and need not be named. README names modules by path (``connector_envs/env.py``, ``task.py``,
``tasks/``) in its first column; the layer table names them bare (``env``, ``tasks/``) in its second,
where a parenthesis lists a sub-package's members (``graph/`` (``model``, ...)), which do not count.
"""

from __future__ import annotations

import re
from pathlib import Path

from tests.test_layers import LAYERS

ROOT = Path(__file__).resolve().parent.parent
PACKAGE = ROOT / "connector_envs"
README = ROOT / "README.md"
NOTES = ROOT / "docs" / "design-notes.md"


def package_modules(package: Path = PACKAGE) -> list[str]:
    """The package's modules as the docs name them: ``env.py``-style files as ``env``, sub-packages as
    ``graph/``."""
    out = [p.stem for p in package.glob("*.py")]
    out += [f"{p.name}/" for p in package.iterdir() if p.is_dir() and (p / "__init__.py").is_file()]
    return sorted(out)


def _section(text: str, heading: str) -> str:
    """The text under ``heading`` (a Markdown heading line) up to the next heading of its level."""
    level = heading.split(" ", 1)[0]
    parts = re.split(rf"(?m)^{re.escape(heading)}$", text, maxsplit=1)
    assert len(parts) == 2, f"no {heading!r} heading"
    return re.split(rf"(?m)^{level} ", parts[1], maxsplit=1)[0]


def _rows(section: str) -> list[list[str]]:
    """The cells of a Markdown table's body rows (the header and its rule left out)."""
    lines = [line.strip() for line in section.splitlines() if line.strip().startswith("|")]
    return [[cell.strip() for cell in line.strip("|").split("|")] for line in lines[2:]]


def _code(cell: str) -> list[str]:
    """The backticked names of a cell, outside parentheses."""
    return re.findall(r"`([^`]+)`", re.sub(r"\([^)]*\)", "", cell))


def readme_names(text: str) -> set[str]:
    """The modules README's "What is where" names in the first column of its package rows (those that begin
    with ``connector_envs/``), as :func:`package_modules` names them."""
    names = set()
    for row in _rows(_section(text, "## What is where")):
        paths = _code(row[0])
        if not paths or not paths[0].startswith("connector_envs/"):
            continue  # graphs/, examples/, ...: not the package
        for path in paths:
            path = path.removeprefix("connector_envs/")
            names.add(path.removesuffix(".py") if path.endswith(".py") else path)
    return names


def layer_table(text: str) -> dict[str, set[str]]:
    """The layer table of the design notes: layer -> the modules its second column names."""
    return {row[0]: set(_code(row[1])) for row in _rows(_section(text, "## Layers"))}


def missing(modules: list[str], named: set[str]) -> list[str]:
    """``modules`` that ``named`` leaves out, in order."""
    return [m for m in modules if m not in named]


def misfiled(notes: str) -> list[str]:
    """Modules the layer table puts in another layer than ``tests/test_layers.py`` checks their imports
    against (a module that test does not place yet fails there, "in no layer", not here)."""
    documented = {m: layer for layer, mods in layer_table(notes).items() for m in mods}
    enforced = {
        m if (PACKAGE / f"{m}.py").is_file() else f"{m}/": layer for layer, mods in LAYERS for m in mods
    }
    both = sorted(documented.keys() & enforced.keys())
    return [
        f"{m}: {documented[m]} here, {enforced[m]} in test_layers"
        for m in both
        if documented[m] != enforced[m]
    ]


def test_the_package_has_the_modules_the_check_expects():
    modules = package_modules()
    assert {"env", "cli", "__init__", "__main__", "graph/", "tasks/", "strategies/"} <= set(modules)
    assert "graph/model" not in modules and "py.typed" not in modules  # members and data do not count


def test_every_module_is_in_whats_where():
    gone = missing(package_modules(), readme_names(README.read_text()))
    assert not gone, f"README.md's 'What is where' does not name: {', '.join(gone)}"


def test_every_module_is_in_the_layer_table():
    gone = missing(package_modules(), set().union(*layer_table(NOTES.read_text()).values()))
    assert not gone, f"the layer table of docs/design-notes.md does not name: {', '.join(gone)}"


def test_no_doc_names_a_module_that_is_not_there():
    modules = set(package_modules())
    assert sorted(readme_names(README.read_text()) - modules) == []
    assert sorted(set().union(*layer_table(NOTES.read_text()).values()) - modules) == []


def test_the_layer_table_is_the_enforced_one():
    assert list(layer_table(NOTES.read_text())) == [name for name, _ in LAYERS]  # its rows, bottom to top
    wrong = misfiled(NOTES.read_text())
    assert not wrong, f"docs/design-notes.md's layer table: {'; '.join(wrong)}"


def test_the_checks_name_a_module_left_out_or_misfiled():
    # positive controls: the docs with one module's entry taken out, or moved to another row
    readme = README.read_text()
    row = next(line for line in readme.splitlines() if line.startswith("| `connector_envs/cameras.py`"))
    assert missing(package_modules(), readme_names(readme.replace(row + "\n", ""))) == ["cameras"]
    notes = NOTES.read_text()
    assert notes.count("`cameras`, ") == 1
    without = notes.replace("`cameras`, ", "")
    assert missing(package_modules(), set().union(*layer_table(without).values())) == ["cameras"]
    moved = without.replace("| `cli`, ", "| `cli`, `cameras`, ")
    assert misfiled(moved) == ["cameras: apps here, simulation in test_layers"]
    # a sub-package's member in parentheses, or a path in README's second column, stands in for no module
    table = "## Layers\n\n| layer | modules | job |\n|---|---|---|\n| graph | `graph/` (`model`) | x |\n"
    assert layer_table(table) == {"graph": {"graph/"}}
    where = "## What is where\n\n| path | what |\n|---|---|\n| `connector_envs/env.py` | like `dm.py` |\n"
    assert readme_names(where) == {"env"}
