"""Sensitivity of every strategy to the perturbation bound: success per task against the hidden offset's
bound (1-5 mm per axis; the protocol's is 3 mm), one plot, so a reader sees how each strategy degrades
rather than one point.

    python benchmarks/sensitivity.py --trials 3 --workers 2            # run (resumable), plot, write docs
    python benchmarks/sensitivity.py --report-only                     # rebuild plot and table from records

Every operation of every task runs ``--trials`` trials per bound and strategy (a stratified sample: each
operation weighs as in Table 4's task mean), on the leaderboard's seeds; each bound's records live in
``OUT/<bound>mm/`` (a leaderboard folder: resumable, ``--report-only`` rebuilds its tables). The plot goes to
``docs/sensitivity.png``, the table into docs/leaderboard.md between its ``sensitivity`` markers.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
from docsection import write_section

from connector_envs.benchmark import run_leaderboard
from connector_envs.registry import TASKS, TITLES

ROOT = Path(__file__).resolve().parent.parent
BOUNDS_MM = (1, 2, 3, 4, 5)
STRATEGIES = ("random", "grid", "hybrid", "spiral")
COLOURS = {"random": "tab:gray", "grid": "tab:blue", "hybrid": "tab:orange", "spiral": "tab:green"}


def run(out: Path, trials: int, workers: int, report_only: bool) -> dict[int, dict[str, Any]]:
    boards = {}
    for mm in BOUNDS_MM:
        boards[mm] = run_leaderboard(
            out / f"{mm}mm",
            strategies=STRATEGIES,
            trials=trials,
            perturbation=mm / 1000,
            workers=workers,
            report_only=report_only,
            isolate=False,  # our own strategies: in-process is exact (tested) and spares the pipe
        )
    return boards


def plot(boards: dict[int, dict[str, Any]], path: Path) -> None:
    fig, axes = plt.subplots(1, len(TASKS), figsize=(4 * len(TASKS), 3.6), sharey=True)
    for ax, task in zip(axes, TASKS, strict=True):
        for s in STRATEGIES:
            xs = [mm for mm in BOUNDS_MM if task in boards[mm]["tasks"].get(s, {})]
            ys = [boards[mm]["tasks"][s][task] for mm in xs]
            lo = [boards[mm]["tasks_ci95"][s][task][0] for mm in xs]
            hi = [boards[mm]["tasks_ci95"][s][task][1] for mm in xs]
            ax.plot(xs, ys, "o-", color=COLOURS[s], label=s)
            ax.fill_between(xs, lo, hi, color=COLOURS[s], alpha=0.15)
        ax.axvline(3, color="k", lw=0.8, ls=":")
        ax.set_title(TITLES[task])
        ax.set_xlabel("perturbation bound per axis (mm)")
        ax.set_xticks(BOUNDS_MM)
        ax.set_ylim(0, 1.02)
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("success (task mean over operations)")
    axes[-1].legend(loc="lower left")
    fig.suptitle(
        "Success against the hidden offset's bound (dotted: the protocol's 3 mm; bands: 95 % Wilson)"
    )
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def table(boards: dict[int, dict[str, Any]], trials: int) -> str:
    lines = ["| strategy | task | " + " | ".join(f"{mm} mm" for mm in BOUNDS_MM) + " |"]
    lines.append("|---|---|" + "---|" * len(BOUNDS_MM))
    for s in STRATEGIES:
        for task in TASKS:
            cells = [f"{boards[mm]['tasks'].get(s, {}).get(task, float('nan')):.2f}" for mm in BOUNDS_MM]
            lines.append(f"| {s} | {TITLES[task]} | " + " | ".join(cells) + " |")
    faults = sum(n for b in boards.values() for v in b.get("sim_faults", {}).values() for n in v.values())
    n = sum(b["trials"] for b in boards.values())
    lines += [
        "",
        f"{n} trials ({trials} per operation, strategy and bound; seeds from 10 000), "
        f"{sum(b['wall_time'] for b in boards.values()) / 60:.1f} min of trial time; "
        f"{faults} ended in a simulator fault.",
    ]
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--trials", type=int, default=3)
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--out", type=Path, default=ROOT / "baselines" / "sensitivity")
    p.add_argument("--report-only", action="store_true")
    p.add_argument("--doc", type=Path, default=ROOT / "docs" / "leaderboard.md")
    p.add_argument("--png", type=Path, default=ROOT / "docs" / "sensitivity.png")
    args = p.parse_args(argv)
    boards = run(args.out, args.trials, args.workers, args.report_only)
    plot(boards, args.png)
    text = table(boards, args.trials)
    write_section(args.doc, "sensitivity", text)
    print(text)


if __name__ == "__main__":
    main()
