"""Table-1-style evaluation over all steps of the four tasks: given predictions and for the baselines."""

from __future__ import annotations

import json
import os
from collections import Counter
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from ..graph import AssemblyGraph
from ..task import TASKS, load_task
from .baselines import BASELINES
from .metrics import StepScore, TableRow, score_predictions, score_step, table_row
from .steps import Step, steps

Predictions = dict[str, dict[int, list[list[str]]]]


def task_steps(tasks: tuple[str, ...] = TASKS) -> dict[str, tuple[AssemblyGraph, list[Step]]]:
    out = {}
    for name in tasks:
        graph = load_task(name).graph
        out[name] = (graph, steps(graph))
    return out


def truth(tasks: tuple[str, ...] = TASKS) -> Predictions:
    """The ground truth as a predictions file (a perfect prediction; also the file format)."""
    out: Predictions = {}
    for name, (_, ss) in task_steps(tasks).items():
        out[name] = {s.index: [sorted(s.label_of(r) for r in pair) for pair in s.pairs] for s in ss}
    return out


def load_predictions(path: str | os.PathLike[str]) -> Predictions:
    """``{"chair": {"0": [["1A", "2C"], ...], ...}, ...}``; unknown tasks raise naming the valid ones."""
    data = json.loads(Path(path).read_text())
    if not isinstance(data, dict):
        raise ValueError(f"{path}: expected an object keyed by task")
    bad = [t for t in data if t not in TASKS]
    if bad:
        raise ValueError(f"{path}: unknown tasks {bad}; valid: {', '.join(TASKS)}")
    return {t: {int(k): v for k, v in steps_.items()} for t, steps_ in data.items()}


def evaluate(predictions: Mapping[str, Mapping[int, list[list[str]]]]) -> TableRow:
    """Averages over all steps of all tasks that the predictions cover."""
    scores: list[StepScore] = []
    for name, (graph, ss) in task_steps(tuple(predictions)).items():
        scores += score_predictions(graph, ss, predictions[name])
    return table_row(scores)


def baseline(name: str, repeats: int = 200, seed: int = 0, tasks: tuple[str, ...] = TASKS) -> TableRow:
    """Expected Table 1 row of a random baseline: the mean over ``repeats`` draws per step."""
    if name not in BASELINES:
        raise KeyError(f"unknown baseline {name!r}; valid: {', '.join(BASELINES)}")
    rng = np.random.default_rng(seed)
    rows = []
    for _ in range(repeats):
        scores = []
        for graph, ss in task_steps(tasks).values():
            scores += [score_step(graph, s, BASELINES[name](s, rng)) for s in ss]
        rows.append(table_row(scores))
    mean = np.mean(np.array([r[:4] for r in rows]), axis=0)
    return TableRow(*mean.tolist(), rows[0].steps)


def statistics(tasks: tuple[str, ...] = TASKS) -> dict[str, float]:
    """How hard the steps are: steps, candidates and true points per step."""
    ss = [s for _, v in task_steps(tasks).values() for s in v]
    kinds = Counter(t for s in ss for t, _ in s.types)
    return {
        "steps": len(ss),
        "candidates_per_step": float(np.mean([len(s.candidates) for s in ss])),
        "points_per_step": float(np.mean([len(s.points) for s in ss])),
        **{f"pairs_{k}": v for k, v in kinds.items()},
    }


def format_table(rows: Mapping[str, TableRow]) -> str:
    lines = [
        "| method | Pairs F1 | Pairs success | Set F1 | Set success | steps |",
        "|---|---|---|---|---|---|",
    ]
    for name, r in rows.items():
        lines.append(
            f"| {name} | {100 * r.pairs_f1:.2f} | {100 * r.pairs_success:.2f} | {100 * r.set_f1:.2f} | "
            f"{100 * r.set_success:.2f} | {r.steps} |"
        )
    return "\n".join(lines)
