"""Write the committed full protocol's tables into docs/leaderboard.md and its headline table into
README.md, from the records alone: ``python benchmarks/leaderboard_doc.py [--out baselines/leaderboard-full]``.

It runs ``connector-envs leaderboard --report-only`` on the folder (which rewrites its ``leaderboard.*``
files from ``trials.jsonl``, byte for byte the same when the records are) and embeds, between markers:
``full-protocol`` (the task table), ``paired`` (each pair of neighbouring strategies compared trial by trial
per task: exact McNemar), ``hard-operations`` (every operation a search strategy solves less than 95 % of the
time) and, in the README, ``headline``.
"""

from __future__ import annotations

import argparse
import shutil
from pathlib import Path

from docsection import write_section

from connector_envs.benchmark import load_records, markdown, run_leaderboard
from connector_envs.benchmark.paired import paired_comparison, paired_markdown
from connector_envs.benchmark.records import is_current
from connector_envs.registry import TASKS, TITLES

ROOT = Path(__file__).resolve().parent.parent
#: Pairs compared trial by trial: each strategy against the one the protocol expects below it.
PAIRS = (("grid", "random"), ("hybrid", "grid"), ("spiral", "hybrid"))
#: An operation is "hard" when a search strategy (not Random) solves it less often than this.
HARD = 0.95


def paired_section(out: Path, strategies: list[str]) -> str:
    records = [r for r in load_records(out / "trials.jsonl") if is_current(r)]
    rows = []
    for task in TASKS:
        mine = [r for r in records if r.task == task]
        ran = {r.strategy for r in mine}
        for a, b in PAIRS:
            if {a, b} <= ran & set(strategies):
                rows.append((TITLES[task], paired_comparison(mine, a, b)))
    table = paired_markdown((c for _, c in rows), labels=(task for task, _ in rows))
    return (
        table + "\nPaired by trial (same task, operation and seed: the same hidden offset); p is the exact "
        "two-sided McNemar test on the trials only one of the two solved.\n"
    )


def hard_section(board: dict) -> str:
    strategies = sorted({row["strategy"] for row in board["operations"]})
    rate = {(r["strategy"], r["task"], r["operation"]): r["success"] for r in board["operations"]}
    types = {(r["task"], r["operation"]): r["type"] for r in board["operations"]}
    lines = [
        "| task | operation | type | " + " | ".join(strategies) + " |",
        "|---|---|---|" + "---|" * len(strategies),
    ]
    for task in TASKS:
        for (t, op), kind in sorted(types.items()):
            if t != task:
                continue
            if min(rate.get((s, t, op), 1.0) for s in strategies if s != "random") < HARD:
                cells = [f"{rate.get((s, t, op), float('nan')):.2f}" for s in strategies]
                lines.append(f"| {TITLES[t]} | {op} | {kind} | " + " | ".join(cells) + " |")
    return (
        "\n".join(lines) + f"\n\nEvery operation a search strategy solves less than {HARD:.0%} of the time.\n"
    )


def main(out: Path, doc: Path, readme: Path) -> str:
    board = run_leaderboard(out, trials=100, report_only=True, progress=False)
    text = markdown(board)
    write_section(doc, "full-protocol", text)
    write_section(doc, "paired", paired_section(out, board["settings"]["strategies"]))
    write_section(doc, "hard-operations", hard_section(board))
    write_section(readme, "headline", text.split("\n\n")[0])
    shutil.copyfile(out / "leaderboard.png", doc.parent / "leaderboard_full.png")  # the plot in the doc
    return text


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=ROOT / "baselines" / "leaderboard-full")
    parser.add_argument("--doc", type=Path, default=ROOT / "docs" / "leaderboard.md")
    parser.add_argument("--readme", type=Path, default=ROOT / "README.md")
    args = parser.parse_args()
    print(main(args.out, args.doc, args.readme))
