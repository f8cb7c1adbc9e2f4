"""The leaderboard's report: success rates with seed-clustered intervals, Markdown and CSV tables, the bar
chart, and the paper's Table 4 beside them."""

from __future__ import annotations

import csv
import itertools
import json
from collections import defaultdict
from pathlib import Path
from typing import Any

import numpy as np

from ..registry import TASKS, TITLES
from .paper import PAPER_TABLE4, beside_table4, protocol_name
from .records import TrialRecord


def wilson(outcomes: list[bool], confidence: float = 0.95) -> list[float]:
    """The Wilson score interval ``[low, high]`` of a success rate from independent trials."""
    from scipy.stats import binomtest

    ci = binomtest(int(sum(outcomes)), len(outcomes)).proportion_ci(confidence, method="wilson")
    return [float(ci.low), float(ci.high)]


def aggregate(records: list[TrialRecord]) -> dict[str, Any]:
    """Success rates: per operation, per task (mean over its operations, as Table 4), per connector type.

    Every trial is an independent draw (its offset comes from (task, operation, seed):
    :func:`~connector_envs.benchmark.seeds.env_seed`), so each rate comes with the 95 % Wilson interval of
    its successes among its trials (:func:`wilson`), per operation and per task (pooled over the task's
    operations, whose trial counts are equal under the protocol): never nan at one trial, never zero-width
    at 3 of 3.

    A trial that ended in a simulator fault (``sim_fault``) is neither a success nor a failure: it is left
    out of every rate and counted in ``sim_faults`` (per strategy and task) instead. A trial the strategy
    failed by faulting (``strategy_fault``: an exception, a bad action, a dead or hung process) is that
    strategy's failure, and also counted in ``strategy_faults``.
    """
    faults: dict[str, dict[str, int]] = defaultdict(lambda: defaultdict(int))
    strategy_faults: dict[str, dict[str, int]] = defaultdict(lambda: defaultdict(int))
    for r in records:
        if r.strategy_fault:
            strategy_faults[r.strategy][r.task] += 1
    wall_time = float(sum(r.wall_time for r in records))
    valid = []
    for r in records:
        if r.sim_fault:
            faults[r.strategy][r.task] += 1
        else:
            valid.append(r)
    records = valid
    per_op: dict[tuple[str, str, int], list[bool]] = defaultdict(list)
    per_type: dict[tuple[str, str], list[bool]] = defaultdict(list)
    per_task: dict[tuple[str, str], list[bool]] = defaultdict(list)
    op_type: dict[tuple[str, int], str] = {}
    for r in records:
        per_op[(r.strategy, r.task, r.operation)].append(r.success)
        per_type[(r.strategy, r.operation_type)].append(r.success)
        per_task[(r.strategy, r.task)].append(r.success)
        op_type[(r.task, r.operation)] = r.operation_type
    tasks: dict[str, dict[str, float]] = defaultdict(dict)
    tasks_ci: dict[str, dict[str, list[float]]] = defaultdict(dict)
    by_task: dict[tuple[str, str], list[float]] = defaultdict(list)
    for (strategy, task, _), v in per_op.items():
        by_task[(strategy, task)].append(float(np.mean(v)))
    for (strategy, task), rates in by_task.items():
        tasks[strategy][task] = float(np.mean(rates))
        tasks_ci[strategy][task] = wilson(per_task[(strategy, task)])
    return {
        "tasks": {s: dict(sorted(v.items())) for s, v in sorted(tasks.items())},
        "tasks_ci95": {s: dict(sorted(v.items())) for s, v in sorted(tasks_ci.items())},
        "operations": [
            {
                "strategy": s,
                "task": t,
                "operation": o,
                "type": op_type[(t, o)],
                "trials": len(v),
                "success": float(np.mean(v)),
                "ci95": wilson(v),
            }
            for (s, t, o), v in sorted(per_op.items())
        ],
        "connector_types": {f"{s}/{c}": float(np.mean(v)) for (s, c), v in sorted(per_type.items())},
        "trials": len(records),
        "sim_faults": {s: dict(sorted(v.items())) for s, v in sorted(faults.items())},
        "strategy_faults": {s: dict(sorted(v.items())) for s, v in sorted(strategy_faults.items())},
        "mean_steps": float(np.mean([r.steps for r in records])) if records else 0.0,
        "wall_time": wall_time,
    }


def markdown(board: dict[str, Any]) -> str:
    tasks = [t for t in TASKS if any(t in v for v in board["tasks"].values())]
    lines = ["| strategy | " + " | ".join(TITLES[t] for t in tasks) + " |", "|---|" + "---|" * len(tasks)]
    ci = board.get("tasks_ci95", {})
    for s, v in board["tasks"].items():
        cells = [
            f"{v[t]:.3f} [{ci[s][t][0]:.2f}, {ci[s][t][1]:.2f}]"
            if t in ci.get(s, {})
            else f"{v.get(t, float('nan')):.3f}"
            for t in tasks
        ]
        lines.append(f"| {s} (connector-envs, MuJoCo) | " + " | ".join(cells) + " |")
    settings = board.get("settings", {})
    paper = beside_table4(board)
    for s, v in PAPER_TABLE4.items() if paper else ():
        if s in board["tasks"]:
            lines.append(f"| {s} (paper, Isaac Lab) | " + " | ".join(f"{v[t]:.3f}" for t in tasks) + " |")
    lines += ["", "| strategy / connector type | success |", "|---|---|"]
    lines += [f"| {k} | {v:.3f} |" for k, v in board["connector_types"].items()]
    lines += [
        "",
        f"{board['trials']} trials ({settings.get('trials', '?')} per operation and strategy), perturbation "
        f"{settings.get('perturbation', 0) * 1000:g} mm, seeds from {settings.get('seed', '?')}; "
        f"{board['wall_time'] / 60:.1f} min of trial time. "
        + (
            "The paper's rows come from a different simulator; "
            if paper
            else f"Protocol {protocol_name(board)}; "
        )
        + "[low, high] is the 95 % Wilson interval of independent trials.",
    ]
    n_faults, where = _faults(board.get("sim_faults", {}))
    if n_faults:
        lines.append(
            f"**Simulator faults**: {n_faults} trials ended in a simulator fault and count neither as success nor "
            f"as failure ({where}); their records keep the reason (`sim_fault`)."
        )
    else:
        lines.append("No trial ended in a simulator fault.")
    n_strategy, where = _faults(board.get("strategy_faults", {}))
    if n_strategy:
        lines.append(
            f"**Strategy faults**: {n_strategy} trials failed because the strategy faulted (an exception, a bad "
            f"action, a dead or hung process; {where}); they count as its failures, their records keep the "
            "reason (`strategy_fault`)."
        )
    if settings.get("rejected"):
        lines.append(
            f"**Rejected lines**: {settings['rejected']} lines of the records file were not written by this "
            "folder's runner (or are malformed) and were not counted."
        )
    if settings.get("seeds") == "public":
        lines.append("Seeds: public (the public seed rule; a tuning or reproduction run, not a sealed one).")
    if settings.get("missing"):
        lines.append(f"**Incomplete**: {settings['missing']} trials of these settings have not run yet.")
    return "\n".join(lines) + "\n"


def _faults(counts: dict[str, dict[str, int]]) -> tuple[int, str]:
    """How many trials of ``counts`` (strategy -> task -> trials) and where, as the table's note says it."""
    where = "; ".join(
        f"{s}: " + ", ".join(f"{TITLES.get(t, t)} {n}" for t, n in v.items()) for s, v in counts.items()
    )
    return sum(n for v in counts.values() for n in v.values()), where


def ranking(rates: dict[str, float]) -> str:
    """Strategies from the least to the most successful, ``a < b`` (``a = b`` when equal to 3 places)."""
    order = sorted(rates, key=lambda s: (round(rates[s], 3), s))
    text = order[0]
    for prev, s in itertools.pairwise(order):
        text += (" = " if round(rates[prev], 3) == round(rates[s], 3) else " < ") + s
    return text


def reference_markdown(board: dict[str, Any], reference: dict[str, Any], name: str) -> str:
    """How far this run's task rates are from a reference run's (e.g. the committed full protocol), and
    whether the strategies come in the same order per task."""
    lines = [
        f"| strategy | task | this run [95 %] | {name} | difference | {name} inside this run's interval |",
        "|---|---|---|---|---|---|",
    ]
    ci = board.get("tasks_ci95", {})
    for s, rates in board["tasks"].items():
        for t, rate in rates.items():
            ref = reference["tasks"].get(s, {}).get(t)
            if ref is None:
                continue
            low, high = ci.get(s, {}).get(t, [rate, rate])
            lines.append(
                f"| {s} | {TITLES.get(t, t)} | {rate:.3f} [{low:.2f}, {high:.2f}] | {ref:.3f} | {rate - ref:+.3f} "
                f"| {'yes' if low <= ref <= high else '**no**'} |"
            )
    lines += ["", f"| task | order in this run | order in {name} |", "|---|---|---|"]
    for t in TASKS:
        here = {s: v[t] for s, v in board["tasks"].items() if t in v and t in reference["tasks"].get(s, {})}
        if len(here) > 1:
            there = {s: reference["tasks"][s][t] for s in here}
            lines.append(f"| {TITLES[t]} | {ranking(here)} | {ranking(there)} |")
    return "\n".join(lines) + "\n"


def operations_markdown(board: dict[str, Any]) -> str:
    """Success per operation: one row per (task, operation), one column per strategy."""
    strategies = sorted({row["strategy"] for row in board["operations"]})
    cells: dict[tuple[str, int], dict[str, float]] = defaultdict(dict)
    types: dict[tuple[str, int], str] = {}
    for row in board["operations"]:
        cells[(row["task"], row["operation"])][row["strategy"]] = row["success"]
        types[(row["task"], row["operation"])] = row["type"]
    order = sorted(cells, key=lambda k: (TASKS.index(k[0]) if k[0] in TASKS else len(TASKS), k[0], k[1]))
    lines = [
        "| task | operation | type | " + " | ".join(strategies) + " |",
        "|---|---|---|" + "---|" * len(strategies),
    ]
    for task, op in order:
        values = " | ".join(
            f"{cells[(task, op)][s]:.2f}" if s in cells[(task, op)] else "-" for s in strategies
        )
        lines.append(f"| {TITLES.get(task, task)} | {op} | {types[(task, op)]} | {values} |")
    return "\n".join(lines) + "\n"


def write_outputs(board: dict[str, Any], out: Path) -> None:
    (out / "leaderboard.json").write_text(json.dumps(board, indent=1) + "\n")
    with (out / "leaderboard.csv").open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["strategy", "task", "operation", "type", "trials", "success"])
        for row in board["operations"]:
            w.writerow(
                [
                    row["strategy"],
                    row["task"],
                    row["operation"],
                    row["type"],
                    row["trials"],
                    f"{row['success']:.4f}",
                ]
            )
    (out / "leaderboard.md").write_text(markdown(board) + "\nPer operation:\n\n" + operations_markdown(board))
    plot(board, out / "leaderboard.png")
    from .html import html_page

    (out / "leaderboard.html").write_text(html_page(board, out / "leaderboard.png"))


def plot(board: dict[str, Any], path: Path) -> None:
    """The task table as bars (:func:`task_figure`), written to ``path``."""
    import matplotlib.pyplot as plt

    fig, _ = task_figure(board)
    fig.savefig(path, dpi=130, bbox_inches="tight")
    plt.close(fig)


def task_figure(board: dict[str, Any]) -> tuple[Any, Any]:
    """Success per task and strategy as bars (the paper's Table 4 as ticks beside the paper's protocol),
    the legend outside the axes so that it covers no bar; (figure, axes)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    tasks = [t for t in TASKS if any(t in v for v in board["tasks"].values())]
    strategies = list(board["tasks"])
    fig, ax = plt.subplots(figsize=(9, 4))
    width = 0.8 / max(1, len(strategies))
    x = np.arange(len(tasks))
    paper = beside_table4(board)
    for i, s in enumerate(strategies):
        ours = [board["tasks"][s].get(t, 0.0) for t in tasks]
        bars = ax.bar(x + i * width, ours, width, label=f"{s} (ours)")
        if paper and s in PAPER_TABLE4:
            ax.scatter(
                x + i * width,
                [PAPER_TABLE4[s][t] for t in tasks],
                marker="_",
                s=300,
                color="black",
                zorder=3,
                label="paper, Isaac Lab" if i == 0 else None,
            )
        for b, v in zip(bars, ours, strict=True):
            ax.text(b.get_x() + b.get_width() / 2, v + 0.01, f"{v:.2f}", ha="center", fontsize=7)
    ax.set_xticks(x + width * (len(strategies) - 1) / 2, [TITLES[t] for t in tasks])
    ax.set_ylim(0, 1.05)
    ax.set_ylabel("success rate (mean over operations)")
    ax.set_title(
        "Connection strategies (black ticks: the paper's Table 4, a different simulator)"
        if paper
        else f"Connection strategies, protocol {protocol_name(board)}",
        fontsize=9,
    )
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), frameon=False)
    fig.tight_layout()
    return fig, ax
