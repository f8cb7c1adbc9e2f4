"""The one seed rule of the project: which seeds tune, train, validate and evaluate.

* Seeds below :data:`FIRST_LEADERBOARD_SEED` (10 000) are for tuning, training and model selection;
  the leaderboard's trials use seeds from it on and nothing is tuned on them.
* Training env ``k`` of a run with seed ``s`` (``0 <= s <`` :data:`SEED_STRIDE`) draws its episodes from the
  stream seeded ``s + SEED_STRIDE * k``; the evaluation callback from ``EVAL_SEED_BASE + s``.
* Model selection (``connector-envs select``) uses seeds from :data:`VALIDATION_SEED` (9 000) on.
* Trial ``i`` of a leaderboard operation has seed ``first_seed + i`` (its record's ``seed``); the env is
  reset with :func:`env_seed` of (task, operation, seed), so every trial's hidden offset is an independent
  draw (with one seed for all operations of a task, 100 trials were 100 offsets per task, and seeds
  10 000-10 019 happened to be easy).
* A **sealed** run (the leaderboard's default) mixes a secret of the run (:func:`new_secret`, OS entropy)
  into both the env's reset seed and the strategy's seed (:func:`strategy_seed`), so neither the hidden
  offset nor the sensor noise is a public function of the trial seed: a strategy that replays the seed rule
  or matches its first observation against the public seeds learns nothing. The secret is revealed in the
  run's ``settings.json`` once the run is complete (:mod:`~connector_envs.benchmark.seal`), so every trial
  can be reproduced afterwards. A **public-seed** run (``secret=None``) is the rule as it was: for tuning,
  and for the committed tables made before runs were sealed.
"""

from __future__ import annotations

import hashlib
import os
import zlib

import numpy as np

#: The leaderboard's seeds start here; strategies were tuned on seeds 0-999.
FIRST_LEADERBOARD_SEED = 10_000
#: Seeds between parallel training envs of one run.
SEED_STRIDE = 1000
#: The evaluation callback's seeds during training, and the validation seeds of model selection.
EVAL_SEED_BASE = FIRST_LEADERBOARD_SEED - SEED_STRIDE
VALIDATION_SEED = EVAL_SEED_BASE


def trial_seed(first_seed: int, trial: int) -> int:
    """The seed of trial ``trial`` of an operation."""
    return first_seed + trial


#: Bytes of a sealed run's secret.
SECRET_BYTES = 32


def new_secret() -> bytes:
    """A fresh run secret from the OS's entropy pool."""
    return os.urandom(SECRET_BYTES)


def seal_id(secret: bytes | None) -> str:
    """The public name of a secret (what a record's ``seal`` holds): ``""`` for public seeds."""
    return "" if secret is None else hashlib.sha256(b"connector-envs seal\0" + secret).hexdigest()[:16]


def _secret_words(secret: bytes | None, purpose: int) -> list[int]:
    if secret is None:
        return []
    if len(secret) != SECRET_BYTES:
        raise ValueError(f"a run secret has {SECRET_BYTES} bytes, got {len(secret)}")
    return [purpose, *np.frombuffer(secret, dtype=np.uint32).tolist()]


def _operation_word(operation: int) -> int:
    """The operation as seed entropy (non-negative): an operation's index, or for the assembly track's whole
    episode (operation -1) a word no operation has."""
    return operation if operation >= 0 else 2**32 + operation


def env_seed(task: str, operation: int, seed: int, secret: bytes | None = None) -> int:
    """The env's reset seed for a trial: a hash of (task, operation, seed), so trials are independent, and of
    the run's ``secret`` in a sealed run (then unpredictable without it)."""
    entropy = [seed, _operation_word(operation), zlib.crc32(task.encode()), *_secret_words(secret, 1)]
    return int(np.random.SeedSequence(entropy).generate_state(1, dtype=np.uint64)[0] >> 1)


def strategy_seed(task: str, operation: int, seed: int, secret: bytes | None = None) -> int:
    """The seed a strategy is constructed with: the trial seed itself in a public-seed run (as before), and in
    a sealed run a hash unrelated to :func:`env_seed` (knowing it tells nothing of the env's)."""
    if secret is None:
        return seed
    entropy = [seed, _operation_word(operation), zlib.crc32(task.encode()), *_secret_words(secret, 2)]
    return int(np.random.SeedSequence(entropy).generate_state(1, dtype=np.uint32)[0])
