"""Set Matching and Pair Matching (Section IV-A): per step, success = exact match, F1 from TP / FP / FN;
parts joined by an equivalence edge count as identical (a point on one leg matches the same point on its
twin). Matching is on multisets of canonical points, so two twins' points are never merged into one."""

from __future__ import annotations

from collections import Counter
from collections.abc import Iterable, Mapping
from typing import NamedTuple

from ..graph import AssemblyGraph, AttachmentRef
from .steps import Step

Canonical = tuple[str, str]


class Score(NamedTuple):
    f1: float
    success: bool
    tp: int
    fp: int
    fn: int


class StepScore(NamedTuple):
    pairs: Score
    set: Score


class TableRow(NamedTuple):
    """Averages over steps, as Table 1 (fractions, not percent)."""

    pairs_f1: float
    pairs_success: float
    set_f1: float
    set_success: float
    steps: int


def canonical(graph: AssemblyGraph, ref: AttachmentRef) -> Canonical:
    return (graph.equivalence_classes()[ref.part], ref.point)


def _score(pred: Counter, truth: Counter) -> Score:
    tp = sum((pred & truth).values())
    fp = sum(pred.values()) - tp
    fn = sum(truth.values()) - tp
    f1 = 1.0 if tp == fp == fn == 0 else 2 * tp / (2 * tp + fp + fn)
    return Score(f1, fp == 0 and fn == 0, tp, fp, fn)


def score_step(graph: AssemblyGraph, step: Step, pairs: Iterable[Iterable[AttachmentRef]]) -> StepScore:
    """Score one step's predicted unordered pairs (the predicted set is the points they use)."""
    pred_pairs = [tuple(p) for p in pairs]
    canon = lambda r: canonical(graph, r)  # noqa: E731
    pp = Counter(frozenset(Counter(canon(r) for r in p).items()) for p in pred_pairs)
    tp_ = Counter(frozenset(Counter(canon(r) for r in p).items()) for p in step.pairs)
    ps = Counter(canon(r) for p in pred_pairs for r in p)
    ts = Counter(canon(r) for p in step.pairs for r in p)
    return StepScore(_score(pp, tp_), _score(ps, ts))


def table_row(scores: Iterable[StepScore]) -> TableRow:
    scores = list(scores)
    n = max(1, len(scores))
    return TableRow(
        sum(s.pairs.f1 for s in scores) / n,
        sum(s.pairs.success for s in scores) / n,
        sum(s.set.f1 for s in scores) / n,
        sum(s.set.success for s in scores) / n,
        len(scores),
    )


def score_predictions(
    graph: AssemblyGraph, steps: list[Step], predictions: Mapping[int, list[list[str]]]
) -> list[StepScore]:
    """Score label predictions (``{step index: [["1A", "2C"], ...]}``); a step with no prediction scores as
    predicting nothing. Unknown labels raise ``ValueError`` naming the valid ones."""
    out = []
    for step in steps:
        labelled = predictions.get(step.index, [])
        pairs = []
        for pair in labelled:
            bad = [lab for lab in pair if lab not in step.candidates]
            if bad:
                raise ValueError(
                    f"step {step.index}: unknown labels {bad}; valid: {', '.join(step.candidates)}"
                )
            pairs.append([step.candidates[lab] for lab in pair])
        out.append(score_step(graph, step, pairs))
    return out
