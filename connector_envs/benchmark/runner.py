"""Running trials: one trial of a strategy through :class:`~connector_envs.strategies.HideGroundTruth`,
and batches of them on a process pool, a thread pool or Ray."""

from __future__ import annotations

import os
import time
from collections import deque
from collections.abc import Callable, Iterable, Sequence
from concurrent.futures import Future, ProcessPoolExecutor, ThreadPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from typing import Any

from ..protocol import PAPER, Protocol
from ..registry import operation_count
from ..strategies import EachOperation, Episode
from ..strategies.isolated import TRIAL_TIMEOUT, IsolatedStrategy, StrategyError, close_spare, make_strategy
from ..strategies.names import VALID_NAMES, UnknownStrategyError, is_strategy_name, parse_strategy_name
from ..strategies.sandbox import die_with_parent
from .flights import run_in_flight
from .records import ASSEMBLY, TrialKey, TrialRecord
from .seeds import env_seed, strategy_seed, trial_seed
from .trial_env import env_for, trial_record

#: Parallel backends of :func:`run_batches`.
BACKENDS = ("process", "thread", "ray")
#: The leaderboard's tracks: each operation as an episode of its own (the paper's protocol), or each task's whole
#: assembly as one episode (the graph's order, an independent hidden offset per operation, the actual poses of
#: earlier fastenings carried forward).
TRACKS = ("operations", "assembly")


def check_strategy_names(names: Sequence[str]) -> None:
    """Check strategy names before anything runs.

    Raises:
        UnknownStrategyError: A name is neither a scripted strategy, ``policy:PATH`` nor
            ``py:module:Class`` (the message lists the valid ones); a ``KeyError``.
        FileNotFoundError: A ``policy:PATH`` names neither a file nor a shipped policy.
        ValueError: A policy's file is not a model archive (a zip: SB3's format), e.g. cut short.
    """
    bad = [n for n in names if not is_strategy_name(n)]
    if bad:
        raise UnknownStrategyError(f"unknown strategies {bad}; valid: {VALID_NAMES}")
    import zipfile

    from ..strategies.shipped import resolve_policy

    for name in map(parse_strategy_name, names):
        if name.kind == "policy":
            path = resolve_policy(name.target)  # raises, listing the shipped names
            if not zipfile.is_zipfile(path):  # read as bytes here; only the strategy's process loads it
                raise ValueError(f"{path} is not a model file (not a zip archive: corrupt or cut short?)")


def run_trial(
    key: TrialKey,
    protocol: Protocol = PAPER,
    isolate: bool = True,
    secret: bytes | None = None,
    trial_timeout: float = TRIAL_TIMEOUT,
) -> TrialRecord:
    """One trial: the strategy sees the env only through :class:`~connector_envs.strategies.HideGroundTruth`,
    from its own confined process unless ``isolate`` is False (:class:`~connector_envs.strategies.isolated.IsolatedStrategy`:
    no object of this process is reachable from it); the record is made from the unwrapped env's ground
    truth. ``secret`` (a sealed run's) enters the env's and the strategy's seeds
    (:func:`~connector_envs.benchmark.seeds.env_seed`); ``None`` uses the public seed rule.

    A strategy that fails (an exception, a bad or non-finite action, a dead process, or more than
    ``trial_timeout`` seconds of wall clock) fails this trial: the record says why (``strategy_fault``).
    (A run's batches go through :func:`run_batch`: two isolated trials in flight, each next trial's process
    started ahead.)"""
    assembly = key.operation == ASSEMBLY  # the whole assembly as one episode
    env = env_for(key, protocol)
    check_strategy_names([key.strategy])
    seed = strategy_seed(key.task, key.operation, key.seed, secret)
    t0 = time.perf_counter()
    reset_seed = env_seed(key.task, key.operation, key.seed, secret)
    fault = ""
    strategy: Any = None
    episode: Episode | None = None
    try:
        if isolate:
            strategy = IsolatedStrategy(key.strategy, seed, deadline=time.monotonic() + trial_timeout)
        else:
            strategy = make_strategy(key.strategy, seed)
        episode = Episode(env, EachOperation(strategy) if assembly else strategy, seed=reset_seed)
        for _ in episode:
            pass
    except StrategyError as exc:
        fault = str(exc)[:2000] or "StrategyError"
    except Exception as exc:  # in-process: the strategy's own exception
        if isolate:
            raise  # the runner's, not the strategy's: a bug to see
        fault = f"{type(exc).__name__}: {exc}"[:2000]
    finally:
        if isinstance(strategy, IsolatedStrategy):
            strategy.close()
    if fault and strategy is None:  # it failed before the episode began: the record is of this trial's start
        env.reset(seed=reset_seed)
    steps = episode.steps if episode is not None else 0  # the steps taken, also when the strategy failed
    return trial_record(key, env.unwrapped, protocol, secret, steps, time.perf_counter() - t0, fault)


def run_batch(
    keys: list[TrialKey],
    protocol: Protocol,
    isolate: bool = True,
    secret: bytes | None = None,
    trial_timeout: float = TRIAL_TIMEOUT,
) -> list[TrialRecord]:
    """``keys``' trials; isolated, two at a time stepped in turn (:mod:`.flights`: one trial's env steps
    while the other's strategy thinks), each next trial's strategy process started during a trial
    (benchmarks/isolation_overhead.py measures what isolation costs)."""
    if not isolate:
        return [run_trial(k, protocol, False, secret, trial_timeout) for k in keys]
    try:
        return run_in_flight(keys, protocol, secret, trial_timeout)
    finally:
        close_spare()


def trial_keys(
    tasks: Iterable[str],
    strategies: Iterable[str],
    trials: int,
    seed: int,
    operations: Sequence[int] | None = None,
    track: str = "operations",
) -> list[TrialKey]:
    """The trials of a run: per task, each operation (``operations``: these only) or, on the ``assembly``
    track, the whole assembly (:data:`~connector_envs.benchmark.records.ASSEMBLY`), then each strategy, then
    ``trials`` seeds."""
    if track not in TRACKS:
        raise ValueError(f"track must be one of {', '.join(TRACKS)}, got {track!r}")
    if track == "assembly" and operations is not None:
        raise ValueError("the assembly track runs each task's whole assembly: it takes no operations")
    keys = []
    for task in tasks:
        n_ops = operation_count(task)
        if track == "assembly":
            chosen: Sequence[int] = (ASSEMBLY,)
        else:
            chosen = range(n_ops) if operations is None else operations
        for op in chosen:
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


#: How often a batch is resubmitted after its worker process died (then the run stops with the error).
POOL_RETRIES = 3


def _worker_init(lock_fd: int | None) -> None:  # pragma: no cover - runs in the pool's workers
    """A forked worker lets go of the run folder's lock (so the lock dies with the runner) and dies with
    the runner (an orphan would run on)."""
    if lock_fd is not None:
        try:
            os.close(lock_fd)
        except OSError:
            pass
    die_with_parent()


def run_batches(
    batches: list[list[TrialKey]],
    protocol: Protocol,
    workers: int,
    backend: str,
    write: Callable[[list[TrialRecord]], None],
    isolate: bool = True,
    secret: bytes | None = None,
    trial_timeout: float = TRIAL_TIMEOUT,
    lock_fd: int | None = None,
    stop_before: Callable[[list[TrialKey]], bool] | None = None,
) -> bool:
    """Run the batches and hand each batch's records to ``write`` (in order for the pools). A pool whose
    worker died is replaced and the unfinished batches resubmitted (:data:`POOL_RETRIES` times).

    ``stop_before`` is asked once per batch, in order, before it is started: once it says True, that batch
    and the rest are not run (those started finish and are written). Batches are started a few at a time
    (twice the workers), so a stop takes effect within a batch or two. Returns whether every batch ran."""
    args = (protocol, isolate, secret, trial_timeout)
    approve = _Approval(batches, stop_before)
    window = 2 * max(1, workers)
    if backend == "ray":
        return _run_ray(approve, window, workers, write, args)
    if workers == 1:
        while (b := approve.next()) is not None:
            write(run_batch(b, *args))
            approve.done()
        return not approve.stopped
    if backend == "thread" and isolate:
        raise ValueError("--backend thread runs strategies in-process: pass isolate=False (--in-process)")
    for attempt in range(POOL_RETRIES + 1):
        if backend == "process":
            pool: Any = ProcessPoolExecutor(workers, initializer=_worker_init, initargs=(lock_fd,))
        else:
            pool = ThreadPoolExecutor(max_workers=workers)
        with pool:
            inflight: deque[Future[list[TrialRecord]]] = deque()
            approve.restart()  # after a dead worker: the approved, unwritten batches again first
            try:
                while True:
                    while len(inflight) < window and (b := approve.next()) is not None:
                        inflight.append(pool.submit(run_batch, b, *args))
                    if not inflight:
                        return not approve.stopped
                    write(inflight[0].result())
                    inflight.popleft()
                    approve.done()
            except BrokenProcessPool:
                for f in inflight:
                    f.cancel()
                if attempt == POOL_RETRIES:
                    raise
                import warnings

                warnings.warn(
                    f"a worker process died; {approve.unwritten} batches run again on a new pool",
                    stacklevel=2,
                )
    return not approve.stopped  # pragma: no cover - the last attempt returns or raises


class _Approval:
    """The batches in order, each approved by ``stop_before`` once (an approved batch is run even when a dead
    worker's pool makes it start again); ``stopped`` once it refused one."""

    def __init__(self, batches: list[list[TrialKey]], stop_before: Callable[[list[TrialKey]], bool] | None):
        self.batches, self.stop_before = batches, stop_before
        self.written = 0  # batches written, a prefix
        self.approved = 0  # batches approved, a prefix (>= written)
        self.started = 0  # batches handed out since the last restart
        self.stopped = False

    def restart(self) -> None:
        self.started = self.written

    def next(self) -> list[TrialKey] | None:
        if self.started < self.approved:  # approved before a pool died: run it without asking again
            self.started += 1
            return self.batches[self.started - 1]
        if self.stopped or self.approved == len(self.batches):
            return None
        b = self.batches[self.approved]
        if self.stop_before is not None and self.stop_before(b):
            self.stopped = True
            return None
        self.approved += 1
        self.started += 1
        return b

    def done(self) -> None:
        self.written += 1

    @property
    def unwritten(self) -> int:
        return len(self.batches) - self.written


def _run_ray(approve: _Approval, window: int, workers: int, write: Any, args: tuple[Any, ...]) -> bool:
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
    pending: list[Any] = []
    while True:
        while len(pending) < window and (b := approve.next()) is not None:
            pending.append(remote.remote(b, *args))
        if not pending:
            return not approve.stopped
        ready, pending = ray.wait(pending, num_returns=1)
        write(ray.get(ready[0]))
        approve.done()


def default_workers() -> int:
    return max(1, min(2, os.cpu_count() or 1))
