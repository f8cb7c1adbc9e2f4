"""Baselines: Random Sampling (random pairs from the step's candidates) and a count-aware variant that is
told how many connectors each component receives (a perfect stage 1)."""

from __future__ import annotations

import numpy as np

from ..graph import AttachmentRef
from .steps import Step


def random_pairs(step: Step, rng: np.random.Generator) -> list[list[AttachmentRef]]:
    """A random number of disjoint pairs (1 to the most that fit), each joining a random candidate of
    component 1 to one of component 2."""
    ones = [r for k, r in step.candidates.items() if k.startswith("1")]
    twos = [r for k, r in step.candidates.items() if k.startswith("2")]
    k = int(rng.integers(1, min(len(ones), len(twos)) + 1))
    return _draw(ones, twos, k, rng)


def count_aware_pairs(step: Step, rng: np.random.Generator) -> list[list[AttachmentRef]]:
    """Exactly as many pairs as the truth has, each joining a random candidate of component 1 to one of
    component 2 (without repeating a point)."""
    ones = [r for k, r in step.candidates.items() if k.startswith("1")]
    twos = [r for k, r in step.candidates.items() if k.startswith("2")]
    return _draw(ones, twos, len(step.pairs), rng)


def _draw(
    ones: list[AttachmentRef], twos: list[AttachmentRef], k: int, rng: np.random.Generator
) -> list[list[AttachmentRef]]:
    a = rng.choice(len(ones), size=k, replace=False)
    b = rng.choice(len(twos), size=k, replace=False)
    return [[ones[i], twos[j]] for i, j in zip(a, b, strict=True)]


BASELINES = {"random": random_pairs, "count_aware": count_aware_pairs}
