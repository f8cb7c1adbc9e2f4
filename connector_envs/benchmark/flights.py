"""Isolated trials in flight together: a worker steps two trials' envs in turn, so that while one trial's
strategy process thinks (a step's crossing costs ~0.1-0.17 ms on a VM, most of it waiting for the other
process to wake), the worker steps the other trial's env instead of waiting.

Each trial keeps everything of its own: its env (a slot of :func:`~connector_envs.benchmark.trial_env.env_for`),
its strategy's process, its seeds and its wall-clock cap; trials are deterministic for their seeds, so a
trial's record is the one it has when run alone (tested), except ``wall_time``, which is the worker's time
spent on it (its share, not the elapsed time while another trial shared the worker).
"""

from __future__ import annotations

import os
import select
import time
from collections import deque
from typing import Any

from ..protocol import Protocol
from ..strategies.isolated import SPIN, TIMEOUT, IsolatedStrategy, StrategyError
from .records import ASSEMBLY, TrialKey, TrialRecord
from .seeds import env_seed, strategy_seed
from .trial_env import env_for, trial_record

#: Trials a worker keeps in flight: two hide the crossing behind the other trial's env step.
IN_FLIGHT = 2


class _Flight:
    """One isolated trial in progress: its observation is with its strategy (or it has ended)."""

    def __init__(
        self,
        key: TrialKey,
        env: Any,
        protocol: Protocol,
        secret: bytes | None,
        trial_timeout: float,
        next_name: str | None,
    ) -> None:
        self.key, self.env, self.protocol, self.secret = key, env, protocol, secret
        self.spent, self.steps, self.fault, self.done = 0.0, 0, "", False
        self.operation: Any = None
        self.strategy: IsolatedStrategy | None = None
        self.sent = time.monotonic()  # when the observation now with the strategy was sent
        reset_seed = env_seed(key.task, key.operation, key.seed, secret)
        start = time.perf_counter()
        try:
            self.strategy = IsolatedStrategy(
                key.strategy,
                strategy_seed(key.task, key.operation, key.seed, secret),
                deadline=time.monotonic() + trial_timeout,
                next_name=next_name,
            )
            obs, info = env.reset(seed=reset_seed)
            self._brief(obs, info)
            self.strategy.send_act(obs, info)
            self.sent = time.monotonic()
        except StrategyError as exc:
            self._fail(exc, reset_seed)
        self.spent += time.perf_counter() - start

    def _brief(self, obs: Any, info: dict[str, Any]) -> None:
        """Reset the strategy at the episode's start and, on the assembly track, at each new operation."""
        assert self.strategy is not None
        self.operation = info.get("operation")
        self.strategy.reset(obs, info)

    def advance(self, wait: float | None = None) -> None:
        """Take the strategy's action (waiting for it up to ``wait`` s; None: the isolation's timeout), step
        the env, and send the next observation; or end the trial."""
        start = time.perf_counter()
        assert self.strategy is not None and not self.done
        try:
            action = self.strategy.receive_act(wait)
            obs, _, terminated, truncated, info = self.env.step(action)
            self.steps += 1
            if terminated or truncated:
                self._end()
            else:
                if self.key.operation == ASSEMBLY and info.get("operation") != self.operation:
                    self._brief(obs, info)
                self.strategy.send_act(obs, info)
                self.sent = time.monotonic()
        except StrategyError as exc:
            self._fail(exc, None)
        self.spent += time.perf_counter() - start

    def due(self, now: float) -> float:
        """Seconds until this trial must be advanced whether its strategy answered or not (its wall-clock cap,
        or the isolation's timeout for one answer); <= 0: now."""
        assert self.strategy is not None
        return min(self.strategy.deadline, self.sent + TIMEOUT) - now

    def answered(self) -> bool:
        assert self.strategy is not None
        return self.strategy.answered()

    def fileno(self) -> int:
        assert self.strategy is not None
        return self.strategy.fileno()

    def lend(self, seconds: float) -> None:
        """Another trial had the worker for ``seconds``: this trial's wall-clock cap moves by as much (the
        cap is on a trial's own share of the worker, as when it runs alone)."""
        if self.strategy is not None:
            self.strategy.deadline += seconds

    def _fail(self, exc: StrategyError, reset_seed: int | None) -> None:
        self.fault = str(exc)[:2000] or "StrategyError"
        if self.strategy is None and reset_seed is not None:  # failed before the episode began
            self.env.reset(seed=reset_seed)
        self._end()

    def _end(self) -> None:
        self.close()
        self.done = True

    def close(self) -> None:
        """End the strategy's process (if it has one)."""
        if self.strategy is not None:
            self.strategy.close()

    def record(self) -> TrialRecord:
        base = self.env.unwrapped
        return trial_record(self.key, base, self.protocol, self.secret, self.steps, self.spent, self.fault)


def run_in_flight(
    keys: list[TrialKey],
    protocol: Protocol,
    secret: bytes | None,
    trial_timeout: float,
    in_flight: int = IN_FLIGHT,
) -> list[TrialRecord]:
    """``keys``' isolated trials, up to ``in_flight`` at a time (started in ``keys``' order, each next
    trial's process started ahead); the records in ``keys``' order.

    A trial is advanced only when its strategy has answered (or its cap or the answer's timeout has come),
    so a strategy that hangs holds up no other trial; while one trial has the worker, the others' caps move
    by as much."""
    if in_flight < 1:
        raise ValueError(f"in_flight must be >= 1, got {in_flight}")
    queue = deque(enumerate(keys))
    flying: dict[int, tuple[int, _Flight]] = {}  # slot -> (index in keys, trial)
    records: dict[int, TrialRecord] = {}

    clock = [time.perf_counter()]  # up to when the worker's time is counted in some trial's wall_time

    def timed(slot: int, work: Any, *args: Any) -> tuple[Any, float]:
        """``work(*args)`` for the trial in ``slot``, its time lent to the other trials' caps; returns its
        result and the worker's time since the last call (the loop's own and its waiting: to be counted in
        this trial's wall_time besides its own, so that the trials' wall_times add up to the worker's)."""
        start = time.perf_counter()
        result = work(*args)
        end = time.perf_counter()
        for other, (_, flight) in flying.items():
            if other != slot:
                flight.lend(end - start)
        idle, clock[0] = start - clock[0], end
        return result, idle

    def open_flight(key: TrialKey, slot: int, upcoming: str | None) -> _Flight:
        # building the env (once per operation, slot and worker) is no trial's time, as in run_trial
        return _Flight(key, env_for(key, protocol, slot), protocol, secret, trial_timeout, upcoming)

    def start(slot: int) -> None:
        while queue:
            i, key = queue.popleft()
            flight, idle = timed(slot, open_flight, key, slot, queue[0][1].strategy if queue else None)
            flight.spent += idle
            if not flight.done:
                flying[slot] = (i, flight)
                return
            records[i] = flight.record()  # failed at its start: the slot takes the next one

    def advance(slot: int, wait: float | None = None) -> None:
        i, flight = flying[slot]
        _, idle = timed(slot, flight.advance, wait)
        flight.spent += idle
        if flight.done:
            records[i] = flight.record()
            del flying[slot]
            start(slot)

    try:
        for slot in range(min(in_flight, len(keys))):
            start(slot)
        while flying:
            now = time.monotonic()
            for slot, late in [(s, f) for s, (_, f) in flying.items() if f.due(now) <= 0]:
                if flying.get(slot, (0, None))[1] is late:  # its cap or its answer's timeout has come: it
                    advance(slot, None if late.answered() else 0.0)  # fails, unless it answered just now
            ready = [(s, f) for s, (_, f) in flying.items() if f.answered()]
            for slot, flight in ready:
                if flying.get(slot, (0, None))[1] is flight:  # (not a trial the slot started since)
                    advance(slot)
            if not ready and flying:
                now = time.monotonic()
                _wait_for_any([f for _, f in flying.values()], min(f.due(now) for _, f in flying.values()))
    finally:  # the runner's own error (a bug to see): no strategy process outlives it
        for _, flight in flying.values():
            flight.close()
    return [records[i] for i in range(len(keys))]


def _wait_for_any(flights: list[_Flight], seconds: float) -> None:
    """Until one of ``flights``' strategies answers, at most ``seconds``: first polling while yielding the
    core (an answer usually comes within ~0.1-0.3 ms: to a process sharing the core), then blocking."""
    until = time.perf_counter() + min(SPIN, seconds)
    while time.perf_counter() < until:
        if any(f.answered() for f in flights):
            return
        os.sched_yield()
    poller = select.poll()
    for f in flights:
        poller.register(f.fileno(), select.POLLIN)
    poller.poll(max(1, int(min(seconds, 1.0) * 1000)))
