"""The benchmark protocol (Section V-C): every operation of every task, N trials per strategy with the
uniform hidden perturbation; per-trial records appended to ``trials.jsonl`` (a rerun skips finished
trials), aggregates as JSON / CSV / Markdown and a bar chart beside the paper's Table 4.

Trial ``i`` of an operation uses seed ``seed + i`` for the env (the perturbation) and for the strategy's
own randomness; tuning used seeds below :data:`FIRST_LEADERBOARD_SEED`, which the leaderboard never does.
"""

from __future__ import annotations

import inspect
import json
from collections.abc import Sequence
from dataclasses import asdict
from pathlib import Path
from typing import Any

from ..registry import TASKS
from .records import TrialRecord, is_current, load_records, model_fingerprint
from .report import aggregate, write_outputs
from .runner import BACKENDS, batches_of, check_strategy_names, run_batches, trial_keys
from .seeds import FIRST_LEADERBOARD_SEED
from .store import copy_records, exclusive, repair


def run_leaderboard(
    out: Path,
    tasks: Sequence[str] = TASKS,
    strategies: Sequence[str] = ("random", "grid", "hybrid", "spiral"),
    trials: int = 100,
    perturbation: float = 0.003,
    workers: int = 1,
    seed: int = FIRST_LEADERBOARD_SEED,
    backend: str = "process",
    progress: bool = True,
    operations: Sequence[int] | None = None,
    report_only: bool = False,
    reuse: Sequence[Path] = (),
    isolate: bool = True,
) -> dict[str, Any]:
    """Run (or resume) the protocol and write the aggregates; returns the leaderboard dictionary.

    Args:
        out: Output folder (``trials.jsonl``, ``leaderboard.{json,csv,md,png}``).
        tasks / strategies: Subsets (valid names listed in the errors).
        trials: Trials per operation and strategy.
        perturbation: Hidden offset bound (m).
        workers: Parallel workers; ``backend`` "process" (default: measured faster here), "thread" or
            "ray" (needs ``pip install connector-envs[ray]`` and a running or local Ray).
        seed: First seed.
        operations: Only these operation indices (e.g. the one a trained policy learned).
        report_only: Run nothing; write the aggregates of the trials already in ``trials.jsonl`` (the
            number still missing is in ``settings["missing"]`` and in the Markdown).
        reuse: Other ``trials.jsonl`` files whose records of the wanted trials (same task, operation,
            strategy, seed and perturbation) are copied into ``out`` instead of being run again, e.g. the
            scripted rows of a full protocol run beside a new policy. Trials are deterministic for a seed,
            so this is exact as long as the strategies and the simulation have not changed since; how many
            were copied is in ``settings["reused"]``.
        isolate: Run each strategy in its own process, where it sees only the observation and the public
            info (:mod:`connector_envs.strategies.isolated`); False runs it in the trial's process (a little
            faster, for code you own; required by the thread backend).

    Raises:
        FileNotFoundError: a ``reuse`` file does not exist (before anything is written), or
            ``report_only`` finds no record of these settings.
        RuntimeError: another run is writing to ``out``.
    """
    from tqdm import tqdm

    bad = [t for t in tasks if t not in TASKS]
    if bad:
        raise KeyError(f"unknown tasks {bad}; valid: {', '.join(TASKS)}")
    check_strategy_names(strategies)
    if trials < 1 or workers < 1:
        raise ValueError("trials and workers must be >= 1")
    if backend not in BACKENDS:
        raise ValueError(f"backend must be one of {', '.join(BACKENDS)}, got {backend!r}")
    for source in reuse:
        if not Path(source).is_file():
            raise FileNotFoundError(f"no trial records to reuse at {source}")
    if report_only and not (out / "trials.jsonl").is_file():
        raise FileNotFoundError(f"no trial records at {out / 'trials.jsonl'}: nothing to report")
    out.mkdir(parents=True, exist_ok=True)
    path = out / "trials.jsonl"
    keys = trial_keys(tasks, strategies, trials, seed, operations)
    wanted = set(keys)
    models = {s: model_fingerprint(s) for s in strategies}  # a retrained policy's old records do not count

    def current(r: TrialRecord) -> bool:
        return r.key in wanted and r.perturbation == perturbation and is_current(r, models)

    with exclusive(out):
        existing = repair(path)
        done = {r.key for r in existing if current(r)}
        copied = copy_records(reuse, path, wanted - done, perturbation, models)
        done |= {r.key for r in copied}
        todo = [k for k in keys if k not in done]
        missing = len(todo) if report_only else 0
        todo = [] if report_only else todo
        bar = tqdm(total=len(todo), desc="trials", disable=not progress, smoothing=0.05)
        with path.open("a") as sink:

            def write(records: list[TrialRecord]) -> None:
                for r in records:
                    sink.write(json.dumps(asdict(r)) + "\n")
                sink.flush()
                bar.update(len(records))

            run_batches(batches_of(todo), perturbation, workers, backend, write, isolate)
        bar.close()
    records = [r for r in load_records(path) if current(r)]
    if report_only and not records:
        raise FileNotFoundError(f"{path} holds no record of these settings: nothing to report")
    board = aggregate(records)
    board["settings"] = {
        "tasks": list(tasks),
        "strategies": list(strategies),
        "trials": trials,
        "perturbation": perturbation,
        "seed": seed,
        "missing": missing,
        "reused": len(copied),
    }
    write_outputs(board, out)
    if not report_only:
        remembered = {k: board["settings"][k] for k in REMEMBERED}
        (out / SETTINGS_FILE).write_text(json.dumps(remembered, indent=1) + "\n")
    return board


#: What a leaderboard folder remembers of the run that made it (``settings.json``).
SETTINGS_FILE = "settings.json"
REMEMBERED = ("tasks", "strategies", "trials", "perturbation", "seed")
#: run_leaderboard's own defaults (the paper's protocol), for the settings nobody gave.
DEFAULTS: dict[str, Any] = {k: inspect.signature(run_leaderboard).parameters[k].default for k in REMEMBERED}


def settings_for(out: Path, **given: Any) -> dict[str, Any]:
    """The settings of a run into ``out``: those given (not None), else what ``out/settings.json``
    remembers of the run that made it, else the paper's protocol (:data:`DEFAULTS`). So
    ``--report-only --out DIR`` reports a folder with the settings it was made with."""
    saved: dict[str, Any] = {}
    path = out / SETTINGS_FILE
    if path.is_file():
        try:
            saved = {k: v for k, v in json.loads(path.read_text()).items() if k in REMEMBERED}
        except json.JSONDecodeError as exc:
            raise ValueError(f"{path} is not valid JSON ({exc}); delete it or pass every setting") from exc
    return {k: given[k] if given.get(k) is not None else saved.get(k, DEFAULTS[k]) for k in REMEMBERED}
