"""What one trial needs on both of its paths (a trial run alone, :func:`~.runner.run_trial`, and trials in
flight together, :mod:`.flights`): the cached env of its operation, and its record made from the env's
ground truth."""

from __future__ import annotations

import threading
from typing import Any

from ..env import AssemblyEnv
from ..protocol import Protocol
from ..strategies import HideGroundTruth
from .records import ASSEMBLY, TrialKey, TrialRecord, model_fingerprint, simulation_version
from .seeds import seal_id

_ENVS: dict[tuple[str, int, str, int, int], Any] = {}  # (task, operation, protocol hash, slot, thread) -> env


def env_for(key: TrialKey, protocol: Protocol, slot: int = 0) -> Any:
    """The env of ``key``'s operation (its whole assembly on the assembly track) under ``protocol``, behind
    :class:`~connector_envs.strategies.HideGroundTruth`: one per operation, worker thread and ``slot`` (trials
    in flight together each need their own, and two threads of the thread backend must never step one
    MuJoCo data; building a model costs ~50 ms)."""
    cache = (key.task, key.operation, protocol.sha, slot, threading.get_ident())
    if cache not in _ENVS:
        operation = None if key.operation == ASSEMBLY else key.operation
        _ENVS[cache] = HideGroundTruth(AssemblyEnv(key.task, operation=operation, protocol=protocol))
    return _ENVS[cache]


def trial_record(
    key: TrialKey,
    base: AssemblyEnv,
    protocol: Protocol,
    secret: bytes | None,
    steps: int,
    wall: float,
    fault: str,
) -> TrialRecord:
    """The record of ``key``'s trial, ended in ``base`` (the unwrapped env: its ground truth, read by the
    runner, never by the strategy) after ``steps`` steps and ``wall`` seconds; ``fault``: the strategy's."""
    outcome = base.outcome()
    success, fastened, completed = outcome.success, outcome.fastened, -1
    assembly = key.operation == ASSEMBLY
    if assembly:  # every operation, in the graph's order (the errors are those of the last one reached)
        completed = base.operations_completed()
        success = fastened = completed == len(base.task.graph.operations())
    operation_type = "assembly" if assembly else outcome.operation_type
    return TrialRecord(
        task=key.task,
        operation=key.operation,
        operation_type=operation_type,
        strategy=key.strategy,
        seed=key.seed,
        success=success and not fault and not outcome.sim_fault,
        fastened=fastened and not fault,
        translation_error=outcome.translation_error,
        rotation_error=outcome.rotation_error,
        steps=steps,
        wall_time=wall,
        perturbation=protocol.perturbation,
        sim_fault=outcome.sim_fault,
        model_sha=model_fingerprint(key.strategy),
        sim_version=simulation_version(key.task, operation_type),
        seal=seal_id(secret),
        strategy_fault=fault,
        protocol=protocol.name,
        protocol_sha=protocol.sha,
        completed=completed,
    )
