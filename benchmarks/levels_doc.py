"""Write each committed level's full per-operation protocol into docs/leaderboard.md (between the
``levels`` markers), from the records alone: ``python benchmarks/levels_doc.py``.

For every level with a folder in :data:`FOLDERS` whose run is complete (its tables written), it runs ``connector-envs
leaderboard --report-only`` on the folder (rewriting its tables from ``trials.jsonl``, byte for byte the
same when the records are) and writes the task table, then how far the level separates the strategies:
the tasks on which the best scripted strategy is below 0.8, and the operations on which the two best
competent strategies (Grid, Hybrid, Spiral) differ by at least 0.1.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from docsection import write_section

from connector_envs.benchmark import load_records, markdown, run_leaderboard
from connector_envs.benchmark.leaderboard import settings_for
from connector_envs.benchmark.records import SIMULATION_VERSION, is_current
from connector_envs.registry import TITLES

ROOT = Path(__file__).resolve().parent.parent
#: The committed full protocol of each level (and of the paper's level with the Panda arm).
FOLDERS = {
    "paper": ROOT / "baselines" / "leaderboard-full",
    "production": ROOT / "baselines" / "leaderboard-production",
    "sensing": ROOT / "baselines" / "leaderboard-sensing",
    "perception": ROOT / "baselines" / "leaderboard-perception",
    "paper+robot=panda": ROOT / "baselines" / "leaderboard-panda",
}
#: The make target that runs (and resumes) each level's folder.
MAKE_TARGET = {
    "paper": "leaderboard-full",
    "production": "leaderboard-production",
    "sensing": "leaderboard-sensing",
    "perception": "leaderboard-perception",
    "paper+robot=panda": "leaderboard-panda",
}
COMPETENT = ("grid", "hybrid", "spiral")
#: The issue's measures of a level that separates methods.
BELOW = 0.8
GAP = 0.1


def separation(board: dict) -> tuple[list[str], list[tuple[str, int, str, float]]]:
    """The tasks whose best scripted strategy is below :data:`BELOW`, and the operations whose two best
    competent strategies differ by at least :data:`GAP` (task, operation, type, gap)."""
    low = [
        t
        for t in board["tasks"].get(COMPETENT[0], {})
        if max(v.get(t, 0.0) for v in board["tasks"].values()) < BELOW
    ]
    rates: dict[tuple[str, int], dict[str, float]] = {}
    types: dict[tuple[str, int], str] = {}
    for row in board["operations"]:
        if row["strategy"] in COMPETENT:
            rates.setdefault((row["task"], row["operation"]), {})[row["strategy"]] = row["success"]
            types[(row["task"], row["operation"])] = row["type"]
    gaps = []
    for key, by in rates.items():
        if len(by) >= 2:
            best, second = sorted(by.values(), reverse=True)[:2]
            if best - second >= GAP - 1e-9:
                gaps.append((key[0], key[1], types[key], best - second))
    return low, sorted(gaps)


def level_section(level: str, out: Path) -> str:
    board = run_leaderboard(out, **settings_for(out), report_only=True, progress=False)
    low, gaps = separation(board)
    n_ops = len({(r["task"], r["operation"]) for r in board["operations"]})
    lines = [f"#### `{level}` (`{out.relative_to(ROOT)}`)", "", markdown(board).split("\n\n")[0], ""]
    missing = board["settings"].get("missing", 0)
    if missing:
        stale = sorted({r.operation_type for r in load_records(out / "trials.jsonl") if not is_current(r)})
        lines += [
            f"**Incomplete**: {missing} of the level's trials are not in its records of this simulation "
            f"(version {SIMULATION_VERSION}; its records of {', '.join(stale) or 'them'} operations are of an "
            f"earlier one and are rerun by `make {MAKE_TARGET.get(level, 'leaderboard')}`): the table and the "
            "measures below count the other operations only.",
            "",
        ]
    lines.append(
        f"Best scripted strategy below {BELOW} on {len(low)} of {len(board['tasks'].get(COMPETENT[0], {}))} "
        f"tasks{' (' + ', '.join(TITLES.get(t, t) for t in low) + ')' if low else ''}; the two best of "
        f"{', '.join(COMPETENT)} differ by >= {GAP} on {len(gaps)} of {n_ops} operations"
        + (
            ": " + ", ".join(f"{TITLES.get(t, t)} {op} ({kind}, {gap:.2f})" for t, op, kind, gap in gaps)
            if gaps
            else ""
        )
        + "."
    )
    return "\n".join(lines) + "\n"


def main(doc: Path) -> str:
    sections = [
        level_section(level, out) for level, out in FOLDERS.items() if (out / "leaderboard.json").is_file()
    ]
    text = "\n".join(sections)
    write_section(doc, "levels", text)
    return text


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--doc", type=Path, default=ROOT / "docs" / "leaderboard.md")
    args = parser.parse_args()
    print(main(args.doc))
