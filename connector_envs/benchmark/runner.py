"""Running trials: one trial of a strategy through :class:`~connector_envs.strategies.HideGroundTruth`,
and batches of them on a process pool, a thread pool or Ray."""

from __future__ import annotations

import os
import time
from collections.abc import Callable, Iterable, Sequence
from concurrent.futures import Future, ProcessPoolExecutor, ThreadPoolExecutor
from typing import Any

from ..env import AssemblyEnv
from ..strategies import HideGroundTruth, run_episode
from ..strategies.isolated import VALID_NAMES, IsolatedStrategy, is_strategy_name, make_strategy
from ..task import load_task
from .records import SIMULATION_VERSION, TrialKey, TrialRecord, model_fingerprint
from .seeds import env_seed, trial_seed

#: Parallel backends of :func:`run_batches`.
BACKENDS = ("process", "thread", "ray")


def check_strategy_names(names: Sequence[str]) -> None:
    """Check strategy names before anything runs.

    Raises:
        KeyError: A name is neither a scripted strategy, ``policy:PATH`` nor ``py:module:Class`` (the
            message lists the valid ones).
        FileNotFoundError: A ``policy:PATH`` names neither a file nor a shipped policy.
    """
    bad = [n for n in names if not is_strategy_name(n)]
    if bad:
        raise KeyError(f"unknown strategies {bad}; valid: {VALID_NAMES}")
    from ..strategies.shipped import resolve_policy

    for name in names:
        if name.startswith("policy:"):
            resolve_policy(name.removeprefix("policy:"))  # raises, listing the shipped names


_ENVS: dict[tuple[str, int, float], Any] = {}


def run_trial(key: TrialKey, perturbation: float = 0.003, isolate: bool = True) -> TrialRecord:
    """One trial: the strategy sees the env only through :class:`~connector_envs.strategies.HideGroundTruth`,
    from its own process unless ``isolate`` is False (:class:`~connector_envs.strategies.isolated.IsolatedStrategy`:
    no object of this process is reachable from it); the record is made from the unwrapped env's ground
    truth."""
    cache = (key.task, key.operation, perturbation)
    if cache not in _ENVS:  # one env per operation and worker: building a model costs ~50 ms
        _ENVS[cache] = HideGroundTruth(
            AssemblyEnv(key.task, operation=key.operation, perturbation=perturbation)
        )
    env = _ENVS[cache]
    check_strategy_names([key.strategy])
    strategy = IsolatedStrategy(key.strategy, key.seed) if isolate else make_strategy(key.strategy, key.seed)
    t0 = time.perf_counter()
    steps, _ = run_episode(env, strategy, seed=env_seed(key.task, key.operation, key.seed))
    outcome = env.unwrapped.outcome()  # ground truth, read by the runner, never by the strategy
    return TrialRecord(
        key.task,
        key.operation,
        outcome.operation_type,
        key.strategy,
        key.seed,
        outcome.success,
        outcome.fastened,
        outcome.translation_error,
        outcome.rotation_error,
        steps,
        time.perf_counter() - t0,
        perturbation,
        outcome.sim_fault,
        model_fingerprint(key.strategy),
        SIMULATION_VERSION,
    )


def run_batch(keys: list[TrialKey], perturbation: float, isolate: bool = True) -> list[TrialRecord]:
    return [run_trial(k, perturbation, isolate) for k in keys]


def trial_keys(
    tasks: Iterable[str],
    strategies: Iterable[str],
    trials: int,
    seed: int,
    operations: Sequence[int] | None = None,
) -> list[TrialKey]:
    keys = []
    for task in tasks:
        n_ops = len(load_task(task).graph.operations())
        for op in range(n_ops) if operations is None else operations:
            for strategy in strategies:
                keys += [TrialKey(task, op, strategy, trial_seed(seed, i)) for i in range(trials)]
    return keys


def batches_of(keys: Sequence[TrialKey], size: int = 8) -> list[list[TrialKey]]:
    """Consecutive trials of one operation, ``size`` at most per batch: each worker's env cache stays warm."""
    batches: list[list[TrialKey]] = []
    for k in keys:
        last = batches[-1][-1] if batches else None
        if (
            last is not None
            and len(batches[-1]) < size
            and (last.task, last.operation) == (k.task, k.operation)
        ):
            batches[-1].append(k)
        else:
            batches.append([k])
    return batches


def run_batches(
    batches: list[list[TrialKey]],
    perturbation: float,
    workers: int,
    backend: str,
    write: Callable[[list[TrialRecord]], None],
    isolate: bool = True,
) -> None:
    """Run every batch and hand each batch's records to ``write`` (in order for the pools)."""
    if backend == "ray":
        _run_ray(batches, perturbation, workers, write, isolate)
    elif workers == 1:
        for b in batches:
            write(run_batch(b, perturbation, isolate))
    else:
        pool_cls = ProcessPoolExecutor if backend == "process" else ThreadPoolExecutor
        if backend == "thread" and isolate:
            raise ValueError("--backend thread runs strategies in-process: pass isolate=False (--in-process)")
        with pool_cls(max_workers=workers) as pool:
            futures: list[Future[list[TrialRecord]]] = [
                pool.submit(run_batch, b, perturbation, isolate) for b in batches
            ]
            for f in futures:
                write(f.result())


def _run_ray(
    batches: list[list[TrialKey]], perturbation: float, workers: int, write: Any, isolate: bool
) -> None:
    try:
        import ray
    except ImportError as exc:  # pragma: no cover - depends on the optional extra
        raise RuntimeError("--backend ray needs Ray: pip install 'connector-envs[ray]'") from exc
    if not ray.is_initialized():
        # RAY_ADDRESS (or `ray start --head` on this machine) joins a cluster; otherwise a local instance
        address = os.environ.get("RAY_ADDRESS")
        ray.init(
            address=address,
            num_cpus=None if address else workers,
            include_dashboard=False,
            log_to_driver=False,
        )
    remote = ray.remote(run_batch)
    pending = [remote.remote(b, perturbation, isolate) for b in batches]
    while pending:
        ready, pending = ray.wait(pending, num_returns=1)
        write(ray.get(ready[0]))


def default_workers() -> int:
    return max(1, min(2, os.cpu_count() or 1))
