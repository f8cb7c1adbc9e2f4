"""Write the committed full protocol's tables into docs/leaderboard.md (between its ``full-protocol``
markers) and its headline table into README.md (``headline``), from the records alone:
``python benchmarks/leaderboard_doc.py [--out baselines/leaderboard-full]``.

It runs ``connector-envs leaderboard --report-only`` on the folder (which rewrites its ``leaderboard.*``
files from ``trials.jsonl``, byte for byte the same when the records are) and embeds the Markdown tables.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from docsection import write_section

from connector_envs.benchmark import markdown, run_leaderboard

ROOT = Path(__file__).resolve().parent.parent


def main(out: Path, doc: Path, readme: Path) -> str:
    board = run_leaderboard(out, trials=100, report_only=True, progress=False)
    text = markdown(board)
    write_section(doc, "full-protocol", text)
    write_section(readme, "headline", text.split("\n\n")[0])
    return text


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=ROOT / "baselines" / "leaderboard-full")
    parser.add_argument("--doc", type=Path, default=ROOT / "docs" / "leaderboard.md")
    parser.add_argument("--readme", type=Path, default=ROOT / "README.md")
    args = parser.parse_args()
    print(main(args.out, args.doc, args.readme))
