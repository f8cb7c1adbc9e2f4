"""Write each committed level's full per-operation protocol into docs/leaderboard.md (between the
``levels`` markers), from the records alone: ``python benchmarks/levels_doc.py``.

For every level with a folder in :data:`FOLDERS` whose run is complete (its tables written), it runs ``connector-envs
leaderboard --report-only`` on the folder (rewriting its tables from ``trials.jsonl``, byte for byte the
same when the records are) and writes the task table, then how far the level separates the strategies:
the tasks on which the best scripted strategy is below 0.8, and the operations on which the two best
competent strategies (Grid, Hybrid, Spiral) differ by at least 0.1. Then the paper level with the Panda arm
beside the floating gripper's (between the ``embodiments`` markers), from the arm's records as far as
they go.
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
#: The committed full protocol of each level.
FOLDERS = {
    "paper": ROOT / "baselines" / "leaderboard-full",
    "production": ROOT / "baselines" / "leaderboard-production",
    "sensing": ROOT / "baselines" / "leaderboard-sensing",
    "perception": ROOT / "baselines" / "leaderboard-perception",
}
#: The make target that runs (and resumes) each level's folder.
MAKE_TARGET = {
    "paper": "leaderboard-full",
    "production": "leaderboard-production",
    "sensing": "leaderboard-sensing",
    "perception": "leaderboard-perception",
}
#: The paper's level with the Franka Panda arm, set beside the floating gripper's (``embodiments`` section).
ARM = ROOT / "baselines" / "leaderboard-panda"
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


def _complete_tasks(board: dict, reference: dict) -> set[tuple[str, str]]:
    """(strategy, task) cells of ``board`` that hold every operation of ``reference``'s with as many trials."""
    want = {(r["strategy"], r["task"], r["operation"]): r["trials"] for r in reference["operations"]}
    have = {(r["strategy"], r["task"], r["operation"]): r["trials"] for r in board["operations"]}
    short = {(s, t) for (s, t, op), n in want.items() if have.get((s, t, op), 0) < n}
    return {(s, t) for s, t, _ in want} - short


def embodiment_section(arm: Path, floating: Path) -> str:
    """The paper level's task rates with the floating gripper and with the Panda arm, side by side (a cell
    the arm's run has not completed yet says so)."""
    ref = run_leaderboard(floating, **settings_for(floating), report_only=True, progress=False)
    board = run_leaderboard(arm, **settings_for(arm), report_only=True, progress=False)
    done = _complete_tasks(board, ref)
    tasks = ref["settings"]["tasks"]
    lines = [
        f"Success per task, floating gripper / Panda arm (`{floating.relative_to(ROOT)}`, "
        f"`{arm.relative_to(ROOT)}`; 100 trials per operation and strategy; seeds: the floating gripper's "
        f"run {ref['settings']['seeds']}, the arm's {board['settings']['seeds']}):",
        "",
        "| strategy | " + " | ".join(TITLES.get(t, t) for t in tasks) + " |",
        "|---" * (len(tasks) + 1) + "|",
    ]
    for strategy in ref["settings"]["strategies"]:
        cells = [
            f"{ref['tasks'][strategy][t]:.3f} / {board['tasks'][strategy][t]:.3f}"
            if (strategy, t) in done
            else f"{ref['tasks'][strategy][t]:.3f} / not run yet"
            for t in tasks
        ]
        lines.append(f"| {strategy} | " + " | ".join(cells) + " |")
    faults = sum(n for by_task in board.get("sim_faults", {}).values() for n in by_task.values())
    lines += [
        "",
        f"The arm's run: {board['trials']} trials of {ref['trials']}, {faults} ended in a simulator fault.",
    ]
    return "\n".join(lines) + "\n"


def main(doc: Path) -> str:
    sections = [
        level_section(level, out) for level, out in FOLDERS.items() if (out / "leaderboard.json").is_file()
    ]
    text = "\n".join(sections)
    write_section(doc, "levels", text)
    if (ARM / "trials.jsonl").is_file():
        write_section(doc, "embodiments", embodiment_section(ARM, FOLDERS["paper"]))
    return text


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--doc", type=Path, default=ROOT / "docs" / "leaderboard.md")
    args = parser.parse_args()
    print(main(args.doc))
