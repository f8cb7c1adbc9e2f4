"""Benchmarks write their tables into the docs between ``<!-- begin NAME -->`` and ``<!-- end NAME -->``
markers, so a table in the docs is always the output of the script named above it."""

from __future__ import annotations

from pathlib import Path


def write_section(path: Path, name: str, text: str) -> None:
    """Replace the text between ``<!-- begin NAME -->`` and ``<!-- end NAME -->`` in ``path``.

    Raises:
        ValueError: ``path`` has no such section (nothing is written).
    """
    begin, end = f"<!-- begin {name} -->", f"<!-- end {name} -->"
    doc = path.read_text()
    if begin not in doc or end not in doc:
        raise ValueError(f"{path} has no {begin} ... {end} section")
    head, rest = doc.split(begin, 1)
    _, tail = rest.split(end, 1)
    path.write_text(f"{head}{begin}\n{text}\n{end}{tail}")
