"""The benchmark protocol (Section V-C): every operation of every task, N trials per strategy with the
uniform hidden perturbation; per-trial records appended to ``trials.jsonl`` (a rerun skips finished
trials), aggregates as JSON / CSV / Markdown and a bar chart beside the paper's Table 4.

Trial ``i`` of an operation has seed ``seed + i``; in a sealed run (the default) the env's reset seed (the
hidden offset, the sensor noise) and the strategy's seed also depend on the run's secret
(:mod:`~connector_envs.benchmark.seal`), revealed in ``settings.json`` once the run is complete; tuning used
seeds below :data:`FIRST_LEADERBOARD_SEED`, which the leaderboard never does. Every record is signed by the
runner (:mod:`~connector_envs.benchmark.signing`): a line the runner did not write is rejected, and counted in
``settings["rejected"]``.
"""

from __future__ import annotations

import inspect
import json
import signal
import sys
import threading
import time
import warnings
from collections.abc import Iterator, Mapping, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from ..protocol import Protocol, get_protocol
from ..registry import TASKS, check_tasks
from ..strategies.isolated import TRIAL_TIMEOUT, probe_strategy
from ..strategies.sandbox import protect_runner, restore_runner
from .assembly import aggregate_assembly, write_assembly_outputs
from .records import TrialKey, TrialRecord, is_current, load_records, model_fingerprint
from .report import aggregate, write_outputs
from .runner import BACKENDS, batches_of, check_strategy_names, run_batches, trial_keys
from .seal import forget_pending, peek_pending, pending_secret
from .seeds import FIRST_LEADERBOARD_SEED, seal_id
from .signing import folder_key
from .store import copy_records, exclusive, repair

#: The seed modes of a run: ``sealed`` (the leaderboard's: unpredictable until the run is complete) and
#: ``public`` (the public seed rule: for tuning, and the tables committed before runs were sealed).
SEED_MODES = ("sealed", "public")


def run_leaderboard(
    out: Path,
    tasks: Sequence[str] = TASKS,
    strategies: Sequence[str] = ("random", "grid", "hybrid", "spiral"),
    trials: int = 100,
    perturbation: float | None = None,
    workers: int = 1,
    seed: int = FIRST_LEADERBOARD_SEED,
    backend: str = "process",
    progress: bool = True,
    operations: Sequence[int] | None = None,
    report_only: bool = False,
    reuse: Sequence[Path] = (),
    isolate: bool = True,
    seeds: str | None = None,
    trial_timeout: float = TRIAL_TIMEOUT,
    protocol: str | Protocol | Mapping[str, Any] | None = None,
    track: str = "operations",
    time_limit: float | None = None,
) -> dict[str, Any]:
    """Run (or resume) the protocol and write the aggregates; returns the leaderboard dictionary.

    Args:
        out: Output folder (``trials.jsonl``, ``leaderboard.{json,csv,md,png}``).
        tasks / strategies: Subsets (valid names listed in the errors).
        trials: Trials per operation and strategy.
        perturbation: Hidden offset bound (m): a change of the protocol's (None: the protocol's).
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
        seeds: ``"sealed"`` (a secret of the run enters every trial's seeds, revealed in ``settings.json``
            when the run is complete) or ``"public"`` (the public seed rule; what the committed tables
            made before sealing used). Only records of this mode count. ``None``: the folder's own mode
            (:func:`seed_mode`), ``"sealed"`` for a new folder.
        trial_timeout: Wall-clock seconds one trial may take; past it the strategy fails that trial.
        protocol: The protocol (:mod:`connector_envs.protocol`; a name, a :class:`Protocol` or the record of
            one a ``settings.json`` holds; None: the paper's). Only records of its hash count; its name,
            hash and settings are in ``settings["protocol"]`` and each record.
        track: ``"operations"`` (each operation an episode of its own: the paper's protocol; ``trials`` per
            operation) or ``"assembly"`` (each task's whole assembly as one episode, :mod:`.assembly`;
            ``trials`` per task; tables in ``assembly.{json,md,png}``).
        time_limit: Seconds after which no new operation is started (those started finish, every strategy
            of an operation under one seal); then a sealed run reveals its secret as a complete one does, so
            the trials run so far can be reproduced anywhere, and a later run into ``out`` runs the rest
            under a new secret. For a run that has to continue on another machine (a pending secret lives
            only on the machine that ran its trials). ``settings["missing"]`` counts what is left. SIGTERM
            or a first Ctrl-C stops a run the same way, but at once (after the batches in flight): that
            operation's strategies may then end up under two seals.

    Raises:
        FileNotFoundError: a ``reuse`` file does not exist (before anything is written), or
            ``report_only`` finds no record of these settings.
        RuntimeError: another run is writing to ``out``.
        StrategyError: an isolated strategy cannot be constructed in its process (before any trial).
    """
    from tqdm import tqdm

    check_tasks(tasks)
    check_strategy_names(strategies)
    if trials < 1 or workers < 1:
        raise ValueError("trials and workers must be >= 1")
    if backend not in BACKENDS:
        raise ValueError(f"backend must be one of {', '.join(BACKENDS)}, got {backend!r}")
    proto = get_protocol(protocol)
    if perturbation is not None:
        proto = proto.with_settings(perturbation=perturbation)
    seeds = seed_mode(out) if seeds is None else seeds
    if seeds not in SEED_MODES:
        raise ValueError(f"seeds must be one of {', '.join(SEED_MODES)}, got {seeds!r}")
    if not trial_timeout > 0:
        raise ValueError(f"trial_timeout must be > 0 s, got {trial_timeout!r}")
    if time_limit is not None and not time_limit >= 0:
        raise ValueError(f"time_limit must be >= 0 s, got {time_limit!r}")
    for source in reuse:
        if not Path(source).is_file():
            raise FileNotFoundError(f"no trial records to reuse at {source}")
    if report_only and not (out / "trials.jsonl").is_file():
        raise FileNotFoundError(f"no trial records at {out / 'trials.jsonl'}: nothing to report")
    out.mkdir(parents=True, exist_ok=True)
    path = out / "trials.jsonl"
    keys = trial_keys(tasks, strategies, trials, seed, operations, track)
    wanted = set(keys)
    models = {s: model_fingerprint(s) for s in strategies}  # a retrained policy's old records do not count
    saved = _saved_settings(out)
    spent = set(saved.get("seals") or {})
    # a sealed record counts only where someone can reproduce it: its secret revealed, or pending here
    pending = peek_pending(out, spent) if seeds == "sealed" else None
    known = spent | ({seal_id(pending)} if pending is not None else set())

    def current(r: TrialRecord) -> bool:
        sealed_ok = r.seal in known if seeds == "sealed" else not r.seal
        return r.key in wanted and r.protocol_id == proto.sha and sealed_ok and is_current(r, models)

    secret: bytes | None = None
    problems: list[str] = []
    with exclusive(out) as lock_fd:
        key = folder_key(path, create=True)
        assert key is not None  # create=True makes one
        existing = repair(path, problems)
        done = {r.key for r in existing if current(r)}
        lost = sorted({r.seal for r in existing if seeds == "sealed" and r.seal and r.seal not in known})
        if lost:
            n_lost = sum(r.seal in lost for r in existing)
            warnings.warn(
                f"{path}: {n_lost} records under seals {', '.join(lost)} whose secret is neither revealed nor "
                "pending on this machine (lost with the machine that ran them?): they cannot be reproduced, "
                "so they are not counted and their trials run again",
                stacklevel=2,
            )
        todo = [k for k in keys if k not in done]
        if not report_only:  # what kind of run this folder holds, before any trial (a resume reads it)
            saved.update(seeds=seeds, protocol=proto.record(), track=track)
            _write_settings(out, saved)
        if seeds == "sealed" and todo and not report_only:
            secret = pending_secret(out, spent)
            known.add(seal_id(secret))
        copied = copy_records(
            reuse, path, set(todo), proto.sha, models, seal="" if seeds == "public" else seal_id(secret)
        )
        done |= {r.key for r in copied}
        todo = [k for k in keys if k not in done]
        missing = len(todo) if report_only else 0
        todo = [] if report_only else todo
        if todo and isolate:
            for name in dict.fromkeys(k.strategy for k in todo):
                probe_strategy(name)  # a strategy that cannot even be constructed stops the run here
        bar = tqdm(total=len(todo), desc="trials", disable=not progress, smoothing=0.05)
        previous = protect_runner() if todo else None
        at_time = None if time_limit is None else _stop_at_an_operation(time.monotonic() + time_limit)
        try:
            with _polite_signals() as asked, path.open("a") as sink:

                def stop_before(batch: list[TrialKey]) -> bool:
                    return asked.is_set() or (at_time is not None and at_time(batch))

                def write(records: list[TrialRecord]) -> None:
                    for r in records:
                        sink.write(r.line(key) + "\n")
                    sink.flush()
                    bar.update(len(records))

                run_batches(
                    batches_of(todo),
                    proto,
                    workers,
                    backend,
                    write,
                    isolate,
                    secret,
                    trial_timeout,
                    lock_fd,
                    stop_before,
                )
        finally:
            restore_runner(previous)
            bar.close()
        records, counted = [], set()
        for r in load_records(path):  # the first current record of each trial
            if current(r) and r.key not in counted:
                counted.add(r.key)
                records.append(r)
        if not report_only:
            missing = len(wanted - counted)
        if secret is not None:  # complete, or stopped cleanly: reveal it, so every trial can be reproduced
            _reveal(out, saved, secret)
    if problems:
        warnings.warn(f"{path}: {len(problems)} lines rejected (not counted): {problems[0]}", stacklevel=2)
    if report_only and not records:
        raise FileNotFoundError(f"{path} holds no record of these settings: nothing to report")
    board = (
        aggregate_assembly(records, proto.control_frequency) if track == "assembly" else aggregate(records)
    )
    board["settings"] = {
        "track": track,
        "tasks": list(tasks),
        "strategies": list(strategies),
        "trials": trials,
        "perturbation": proto.perturbation,
        "protocol": proto.record(),
        "seed": seed,
        "seeds": seeds,
        "missing": missing,
        "reused": len(copied),
        "rejected": len(problems),
        "seals": sorted({r.seal for r in records if r.seal}),
    }
    (write_assembly_outputs if track == "assembly" else write_outputs)(board, out)
    if not report_only:
        saved.update({k: board["settings"][k] for k in REMEMBERED})
        _write_settings(out, saved)
    return board


def _reveal(out: Path, saved: dict[str, Any], secret: bytes) -> None:
    """Write ``secret`` into ``out``'s settings (``seals``: id -> hex) and forget its pending file: spent."""
    saved.setdefault("seals", {})[seal_id(secret)] = secret.hex()
    _write_settings(out, saved)
    forget_pending(out)


def reveal_pending(out: Path) -> str:
    """Reveal the pending secret of an interrupted sealed run into ``out`` (killed, or stopped without
    ``time_limit``), so that the trials it ran can be reproduced anywhere; a later run into ``out`` runs the
    rest under a new secret. Returns the revealed seal's id.

    Raises:
        FileNotFoundError: this machine holds no pending secret for ``out`` (it is revealed already, or it
            was kept on the machine that ran the trials).
    """
    with exclusive(out):  # never under a run that is still drawing on the secret
        saved = _saved_settings(out)
        secret = peek_pending(out, set(saved.get("seals") or {}))
        if secret is None:
            raise FileNotFoundError(
                f"no pending secret for {out} on this machine: its runs are revealed already, or their secret "
                "stayed on the machine that ran them"
            )
        _reveal(out, saved, secret)
    return seal_id(secret)


@contextmanager
def _polite_signals() -> Iterator[threading.Event]:
    """While a run's trials run: SIGTERM, or a first SIGINT (Ctrl-C), asks it to stop (the event is set):
    no new batch starts, those in flight finish and are written, and a sealed run reveals its secret as a
    stopped one does (a killed run's pending secret would stay on this machine). A second SIGINT interrupts
    at once. Outside the main thread (no signals there) the event is never set."""
    asked = threading.Event()
    if threading.current_thread() is not threading.main_thread():
        yield asked
        return

    def polite(signum: int, frame: Any) -> None:
        if asked.is_set() and signum == signal.SIGINT:
            raise KeyboardInterrupt
        asked.set()
        print(
            f"\n{signal.Signals(signum).name}: stopping after the trials in flight (Ctrl-C again: at once)",
            file=sys.stderr,
        )

    previous = {s: signal.signal(s, polite) for s in (signal.SIGTERM, signal.SIGINT)}
    try:
        yield asked
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)


def _stop_at_an_operation(deadline: float) -> Any:
    """A ``stop_before`` for :func:`run_batches`: past ``deadline`` (monotonic s), stop before the first batch
    of the next operation, so that every strategy of an operation ran under one seal (they stay paired)."""
    started: list[tuple[str, int]] = []

    def stop_before(batch: list[TrialKey]) -> bool:
        where = (batch[0].task, batch[0].operation)
        if started and where == started[-1]:
            return False
        if time.monotonic() >= deadline:
            return True
        started.append(where)
        return False

    return stop_before


def seed_mode(out: Path) -> str:
    """The seed mode of the folder ``out``: what its ``settings.json`` says; ``"public"`` for a folder made
    before runs were sealed (settings without the mode, or records without settings); ``"sealed"`` for a new
    one."""
    saved = _saved_settings(out)
    if "seeds" in saved:
        return str(saved["seeds"])
    records = out / "trials.jsonl"
    if not (records.is_file() and records.stat().st_size):
        return "public" if saved else "sealed"
    # records without the mode: an interrupted run of a version that wrote its settings only at the end
    return "sealed" if any(r.seal for r in load_records(records)) else "public"


def _saved_settings(out: Path) -> dict[str, Any]:
    path = out / SETTINGS_FILE
    if not path.is_file():
        return {}
    try:
        data = json.loads(path.read_text())
    except (json.JSONDecodeError, ValueError) as exc:
        raise ValueError(f"{path} is not valid JSON ({exc}); delete it or pass every setting") from exc
    return data if isinstance(data, dict) else {}


def _write_settings(out: Path, settings: dict[str, Any]) -> None:
    tmp = out / (SETTINGS_FILE + ".tmp")
    tmp.write_text(json.dumps(settings, indent=1) + "\n")
    tmp.replace(out / SETTINGS_FILE)


#: What a leaderboard folder remembers of the run that made it (``settings.json``).
SETTINGS_FILE = "settings.json"
REMEMBERED = ("tasks", "strategies", "trials", "perturbation", "seed", "seeds", "protocol", "track")
#: run_leaderboard's own defaults (the paper's protocol), for the settings nobody gave.
DEFAULTS: dict[str, Any] = {k: inspect.signature(run_leaderboard).parameters[k].default for k in REMEMBERED}


def settings_for(out: Path, **given: Any) -> dict[str, Any]:
    """The settings of a run into ``out``: those given (not None), else what ``out/settings.json``
    remembers of the run that made it, else the paper's protocol (:data:`DEFAULTS`). So
    ``--report-only --out DIR`` reports a folder with the settings it was made with."""
    saved = {k: v for k, v in _saved_settings(out).items() if k in REMEMBERED}
    saved["seeds"] = seed_mode(out)
    return {k: given[k] if given.get(k) is not None else saved.get(k, DEFAULTS[k]) for k in REMEMBERED}
