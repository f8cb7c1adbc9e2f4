"""Write the committed assembly track's table into docs/leaderboard.md (between the ``assembly-track``
markers) and its plot beside it, from the records alone: ``python benchmarks/assembly_doc.py [--out
baselines/assembly-paper]``.

It runs ``connector-envs leaderboard --track assembly --report-only`` on the folder (which rewrites its
``assembly.*`` files from ``trials.jsonl``, byte for byte the same when the records are).
"""

from __future__ import annotations

import argparse
import shutil
from pathlib import Path

from docsection import write_section

from connector_envs.benchmark import run_leaderboard
from connector_envs.benchmark.assembly import assembly_markdown
from connector_envs.benchmark.leaderboard import settings_for

ROOT = Path(__file__).resolve().parent.parent
OUT = ROOT / "baselines" / "assembly-paper"


def table(out: Path = OUT) -> str:
    """The track's table from ``out``'s records, with the settings the folder remembers."""
    board = run_leaderboard(out, **settings_for(out), report_only=True, progress=False)
    return assembly_markdown(board)


def main(out: Path, doc: Path) -> str:
    text = table(out)
    write_section(doc, "assembly-track", text)
    shutil.copyfile(out / "assembly.png", doc.parent / "assembly_track.png")
    return text


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=OUT)
    parser.add_argument("--doc", type=Path, default=ROOT / "docs" / "leaderboard.md")
    args = parser.parse_args()
    print(main(args.out, args.doc))
