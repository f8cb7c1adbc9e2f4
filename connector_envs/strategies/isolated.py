"""Strategies by name, and strategies run in a separate process that sees only what the protocol allows.

:func:`make_strategy` builds a strategy from its leaderboard name: a scripted one (``grid``, ...), a saved
policy (``policy:PATH/model.zip``) or any class a user brings (``py:package.module:Class``, constructed with
``seed=``).

:class:`IsolatedStrategy` runs it in a process of its own, one per trial, forked from a clean server
process (``forkserver``: a fresh interpreter that imported only numpy and this module, not the runner's
main; no copy of the runner's memory, so no env, no cached env, no secret and no caller's frame is reachable
from it, and nothing carries over from one trial to the next). Before the submitter's code is
imported the process is confined (:mod:`~connector_envs.strategies.sandbox`: no capabilities or another uid,
Landlock, limits). The runner names the next trial's strategy, and its process is started during this
trial (``next_name``).

The pipe protocol is small: the parent sends ``("new", seed)``, ``("reset", obs, public_info)`` and
``("act", obs, public_info)`` (a step whose info is unchanged as :data:`ACT` + the observation's bytes); the
child answers with raw bytes only, a tag byte and its payload (``b"O"``
ok, ``b"A"`` + an action as float64 bytes, ``b"E"`` + an error message), at most :data:`MAX_REPLY` bytes,
so the parent never unpickles anything the strategy's process made and never allocates what it claims.
"""

from __future__ import annotations

import contextlib
import functools
import importlib
import json
import math
import multiprocessing
import os
import pickle
import select
import shutil
import signal
import sys
import tempfile
import threading
import time
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from ..contract import ACTION_SIZE, public
from ..errors import ConnectorEnvsError
from . import sandbox
from .names import parse_strategy_name
from .search import STRATEGIES

#: Seconds a child may take to answer one message before it is killed (a hung strategy fails its trial).
TIMEOUT = 60.0
#: The default wall-clock cap of one trial (an honest trial takes seconds; the slowest ~10 s).
TRIAL_TIMEOUT = 600.0
#: The longest reply the parent reads from a strategy's process.
MAX_REPLY = 1 << 16
#: The tag of a step's message (``ACT`` + the observation's bytes; the public info is the one last sent): a
#: step costs one small write and read each way, no pickling (the crossing is most of isolation's cost).
ACT = b"a"
#: Seconds the runner polls for a step's answer before it blocks (:meth:`StrategyProcess._answered`).
SPIN = 0.0003


class StrategyError(ConnectorEnvsError, RuntimeError):
    """The strategy's process failed, hung or answered something that is not an action."""


def make_strategy(name: str, seed: int) -> Any:
    """A fresh strategy by leaderboard name (:mod:`.names`), seeded.

    Raises:
        UnknownStrategyError: not a valid name (the message lists the valid ones); a ``KeyError``.
        FileNotFoundError: ``policy:PATH`` names no file.
        ImportError / AttributeError: ``py:module:Class`` cannot be imported.
    """
    parsed = parse_strategy_name(name)
    if parsed.kind == "builtin":
        return STRATEGIES[name](seed=seed)
    if parsed.kind == "policy":
        from .learned import TrainedPolicy

        return TrainedPolicy(parsed.target, seed=seed)
    return getattr(importlib.import_module(parsed.module), parsed.cls)(seed=seed)


def _serve(
    conn: Any, name: str, scratch: str, readable: list[str], limits: sandbox.Limits, drop_uid: bool
) -> None:  # pragma: no cover - runs in the child process
    # one observation at a time gains nothing from parallel math, and torch's default thread pool beside
    # other busy processes costs ~10x per step (a learned policy: 14 ms -> 1.4 ms on 2 loaded cores); set
    # before anything imports torch here
    for var in ("OMP_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ[var] = "1"
    try:
        boundary = sandbox.confine(Path(scratch), [Path(p) for p in readable], limits, drop_uid)
    except Exception as exc:  # never run the submitter's code unconfined
        conn.send_bytes(
            b"E" + f"the sandbox could not be set up: {type(exc).__name__}: {exc}".encode()[:2000]
        )
        return
    _warm(name)  # while the process waits as the next trial's, not during a trial
    conn.send_bytes(b"O" + json.dumps(boundary.__dict__).encode())
    strategy, info = None, {}
    while True:
        try:
            raw = conn.recv_bytes()
        except EOFError:
            return
        try:
            if raw[:1] == ACT:  # the step's message: the observation alone, the info as last sent
                msg: tuple[Any, ...] = ("act", raw[1:], info)
            else:
                msg = pickle.loads(raw)  # written by the runner, never by a strategy
            kind = msg[0]
            if kind == "new":
                strategy = make_strategy(name, msg[1])
                conn.send_bytes(b"O")
            elif kind == "reset":
                assert strategy is not None, "reset before new"
                info = msg[2]
                strategy.reset(np.frombuffer(msg[1], dtype=np.float32).copy(), info)
                conn.send_bytes(b"O")
            elif kind == "act":
                assert strategy is not None, "act before new"
                info = msg[2]
                action = strategy.act(np.frombuffer(msg[1], dtype=np.float32).copy(), info)
                conn.send_bytes(b"A" + np.asarray(action, dtype=np.float64).tobytes())
        except Exception as exc:  # the parent turns it into a StrategyError
            conn.send_bytes(b"E" + f"{type(exc).__name__}: {exc}".encode()[:2000])


def _warm(name: str) -> None:  # pragma: no cover - runs in the child process
    """Import what strategy ``name`` needs before its trial: a ``py:`` strategy's module (not constructed:
    the trial constructs it once), a policy's network (read once per process; importing torch and reading
    the file is most of a policy trial's start). A failure is left for the trial to report."""
    try:
        parsed = parse_strategy_name(name)
        if parsed.kind == "py":
            importlib.import_module(parsed.module)
        elif parsed.kind == "policy":
            make_strategy(name, 0)
    except Exception:
        pass


def _context() -> Any:
    ctx = multiprocessing.get_context("forkserver")
    ctx.set_forkserver_preload(["numpy", __name__])
    return ctx


@contextlib.contextmanager
def _main_hidden() -> Iterator[None]:
    """While a process starts, the runner's ``__main__`` has no ``__file__`` and no ``__spec__``, so the new
    process does not import it: it needs only :func:`_serve`, and multiprocessing would run the main script
    (or module) again in every trial's process, ~45-80 ms a trial for one that imports the env. (The fork
    server's own ``"__main__"`` preload does not help: on Python 3.11 it never receives the main's path.)"""
    main = sys.modules.get("__main__")
    saved = {k: main.__dict__[k] for k in ("__file__", "__spec__") if main is not None and k in main.__dict__}
    for k in saved:
        delattr(main, k) if k == "__file__" else setattr(main, k, None)
    try:
        yield
    finally:
        for k, v in saved.items():
            setattr(main, k, v)


def _inherit_forkserver() -> None:  # pragma: no cover - runs in forked children
    """A forked process (a pool worker) uses its parent's fork server if one runs (starting one costs ~0.5 s
    of CPU a worker: the server imports numpy and this module, and with it the env), otherwise starts its own
    when it needs one. The inherited server is not this process's child, so its liveness is not checked
    with ``waitpid`` (which fails here): if it died, starting a process raises and the trial says so."""
    forkserver = sys.modules.get("multiprocessing.forkserver")
    if forkserver is None:  # no server in the parent to inherit (and no import in every fork: ~3 ms)
        return
    from multiprocessing import resource_tracker

    inherited = forkserver._forkserver  # type: ignore[attr-defined]
    server = forkserver.ForkServer()
    if inherited._forkserver_pid is not None:
        server._forkserver_address = inherited._forkserver_address
        server._forkserver_alive_fd = inherited._forkserver_alive_fd
        server._preload_modules = inherited._preload_modules

        def ensure_running() -> None:  # the parent's server, whose pid this process cannot wait on
            resource_tracker.ensure_running()

        server.ensure_running = ensure_running  # type: ignore[method-assign]
    forkserver._forkserver = server  # type: ignore[attr-defined]
    for fn in ("ensure_running", "get_inherited_fds", "connect_to_new_process", "set_forkserver_preload"):
        setattr(forkserver, fn, getattr(server, fn))


if hasattr(os, "register_at_fork"):  # POSIX
    os.register_at_fork(after_in_child=_inherit_forkserver)


@functools.cache
def readable_for(name: str) -> tuple[str, ...]:
    """What the process of strategy ``name`` may read (:func:`sandbox.read_roots`, and a policy's folder and
    the one above it, where its run's config lives). Found once per name and process (~0.6 ms a trial)."""
    extra: list[Path] = []
    parsed = parse_strategy_name(name)
    if parsed.kind == "policy":
        from .shipped import resolve_policy

        model = resolve_policy(parsed.target).resolve()
        extra = [model.parent, model.parent.parent]
    return tuple(str(p) for p in sandbox.read_roots(extra))


@functools.cache
def _can_drop_uid(readable: tuple[str, ...]) -> bool:
    return sandbox.can_drop_uid([Path(p) for p in readable]) and sandbox.open_to_others(
        Path(tempfile.gettempdir())
    )


class StrategyProcess:
    """One confined process for one trial of strategy ``name`` (started at once; :meth:`ready` waits for its
    sandbox)."""

    def __init__(self, name: str, limits: sandbox.Limits | None = None) -> None:
        self.name, self.owner = name, os.getpid()
        self.limits = limits or sandbox.Limits()
        self.scratch = Path(tempfile.mkdtemp(prefix="connector-envs-trial-"))
        readable = readable_for(name)
        drop_uid = _can_drop_uid(readable)
        if drop_uid:
            os.chown(self.scratch, sandbox.NOBODY, sandbox.NOBODY)
        ctx = _context()
        self.conn, child = ctx.Pipe()
        self.process = ctx.Process(
            target=_serve,
            args=(
                child,
                name,
                str(self.scratch),
                [*readable, str(self.scratch)],
                self.limits,
                drop_uid,
            ),
            daemon=True,
        )
        with _main_hidden():
            self.process.start()
        child.close()
        self.poller = select.poll()  # one per process: a selector built per reply costs a step ~20 us
        self.poller.register(self.conn.fileno(), select.POLLIN)
        self.boundary: dict[str, Any] | None = None
        self.info: dict[str, Any] | None = None  # the public info the process last received

    def ready(self, deadline: float) -> None:
        """Wait for the sandbox (its description in :attr:`boundary`).

        Raises:
            StrategyError: the process died, did not answer, or could not be confined.
        """
        if self.boundary is None:
            payload = self._reply("start", deadline)
            self.boundary = json.loads(payload.decode())

    def _answered(self, wait: float) -> bool:
        # a step's answer comes within ~0.1-0.3 ms: yielding the core until then (to the strategy's process
        # if it shares it) saves the wake-up of a blocked process, ~0.05-0.1 ms on a VM; then block
        spin_until = time.perf_counter() + SPIN
        while time.perf_counter() < spin_until:
            if self.poller.poll(0):
                return True
            os.sched_yield()
        return bool(self.poller.poll(max(1, int(wait * 1000))))

    def answered(self) -> bool:
        """Whether a reply is waiting to be read (no waiting)."""
        return bool(self.poller.poll(0))

    def _reply(self, what: str, deadline: float, wait: float | None = None) -> bytes:
        """The payload of the reply to the message ``what``, waited for up to ``wait`` seconds (default
        :data:`TIMEOUT`), never past ``deadline``."""
        wait = min(TIMEOUT if wait is None else wait, deadline - time.monotonic())
        try:
            if wait <= 0 or not self._answered(wait):
                self.close()
                capped = deadline - time.monotonic() <= 0
                raise StrategyError(
                    "the trial ran past its wall-clock cap"
                    if capped
                    else f"the strategy did not answer {what!r} within {TIMEOUT:g} s"
                )
            reply = self.conn.recv_bytes(MAX_REPLY)
        except (EOFError, OSError, BrokenPipeError) as exc:
            self.close()
            raise StrategyError(f"the strategy's process died or answered too much ({exc!r})") from exc
        tag, payload = reply[:1], reply[1:]
        if tag == b"E":
            raise StrategyError(payload.decode(errors="replace"))
        if tag not in (b"O", b"A") or (tag == b"A") != (what == "act"):
            self.close()  # out of step with the protocol: never read from it again
            raise StrategyError(f"the strategy answered {what!r} with something that is not an action")
        return payload

    def request(self, deadline: float, *msg: Any) -> bytes:
        """Send ``msg`` (``("new", seed)``, ``("reset", obs, info)``, ``("act", obs, info)``) and return the
        reply's payload; an ``act`` with the info last sent goes as :data:`ACT` and the observation."""
        self.send(deadline, *msg)
        return self._reply(msg[0], deadline)

    def send(self, deadline: float, *msg: Any) -> None:
        """Send ``msg`` without waiting for its reply (:meth:`request` waits; the next read must be
        ``self._reply(msg[0], deadline)``)."""
        self.ready(deadline)
        try:
            if msg[0] == "act" and msg[2] == self.info:
                self.conn.send_bytes(ACT + msg[1])
            else:
                self.conn.send_bytes(pickle.dumps(msg, protocol=pickle.HIGHEST_PROTOCOL))
                if msg[0] in ("reset", "act"):
                    self.info = msg[2]
        except (OSError, BrokenPipeError) as exc:
            self.close()
            raise StrategyError(f"the strategy's process died ({exc!r})") from exc

    def close(self, wait: bool = True) -> None:
        """Kill the process and everything it started (its process group), remove its scratch folder; with
        ``wait`` False the killing is done now and the reaping in a background thread (off the trial's
        time)."""
        if self.process.pid is not None:
            try:
                os.killpg(self.process.pid, signal.SIGKILL)
            except (ProcessLookupError, PermissionError):
                pass
        if self.process.is_alive():
            self.process.kill()
        if wait:
            self._reap()
        else:
            threading.Thread(target=self._reap, daemon=True).start()

    def _reap(self) -> None:
        self.process.join(timeout=5)
        self.conn.close()
        shutil.rmtree(self.scratch, ignore_errors=True)


class _Ahead:
    """A :class:`StrategyProcess` being started in a background thread (the next trial's)."""

    def __init__(self, name: str, limits: sandbox.Limits) -> None:
        self.name, self.limits, self.owner = name, limits, os.getpid()
        self.process: StrategyProcess | None = None
        self.thread = threading.Thread(target=self._start, daemon=True)
        self.thread.start()

    def _start(self) -> None:
        try:
            self.process = StrategyProcess(self.name, self.limits)
        except Exception:  # the trial that takes it starts its own and sees the error there
            self.process = None

    def take(self) -> StrategyProcess | None:
        self.thread.join()
        return self.process


_AHEAD: _Ahead | None = None


def _take_process(name: str, next_name: str | None, limits: sandbox.Limits) -> StrategyProcess:
    """A started process for strategy ``name`` under ``limits`` (the one started ahead for it, if any), and
    the process of the next trial's strategy ``next_name`` started now, during this trial (none if
    ``None``; a run's trials have the same limits)."""
    global _AHEAD
    ahead, _AHEAD = _AHEAD, None
    process = ahead.take() if ahead is not None and ahead.owner == os.getpid() else None
    if process is not None and (
        ahead.name != name or ahead.limits != limits or not process.process.is_alive()
    ):
        process.close()
        process = None
    if process is None:
        process = StrategyProcess(name, limits)
    if next_name is not None:
        _AHEAD = _Ahead(next_name, limits)
    return process


def close_spare() -> None:
    """Stop the process started ahead (at the end of a batch; before a pool forks its workers)."""
    global _AHEAD
    ahead, _AHEAD = _AHEAD, None
    if ahead is not None and ahead.owner == os.getpid():
        process = ahead.take()
        if process is not None:
            process.close()


class IsolatedStrategy:
    """The strategy ``name`` (seeded) in a confined process of its own (:class:`StrategyProcess`): it
    receives the observation and :data:`~connector_envs.contract.PUBLIC_INFO` only, and its actions are
    checked (shape, finite) before they reach the env. ``deadline`` (``time.monotonic()``) caps the whole
    trial; :meth:`close` ends the process (the runner does after each trial). ``next_name``: the strategy
    of the next trial, whose process is started now (off the next trial's time; :func:`close_spare` stops
    it if no trial takes it)."""

    privileged = False

    def __init__(
        self, name: str, seed: int = 0, deadline: float | None = None, next_name: str | None = None
    ) -> None:
        parse_strategy_name(name)  # raises, listing the valid names
        self.name = name
        self.deadline = time.monotonic() + TRIAL_TIMEOUT if deadline is None else deadline
        # CPU seconds: a backstop behind the wall-clock cap, never before it (twice the trial's time, and at
        # least the default, so that a long --trial-timeout is the cap that holds)
        budget = max(sandbox.Limits.cpu_seconds, 2 * math.ceil(self.deadline - time.monotonic()))
        self.server = _take_process(name, next_name, sandbox.Limits(cpu_seconds=budget))
        self.server.request(self.deadline, "new", seed)

    @property
    def boundary(self) -> dict[str, Any]:
        """What confined the strategy's process (:class:`~connector_envs.strategies.sandbox.Boundary`)."""
        assert self.server.boundary is not None
        return self.server.boundary

    def reset(self, obs: np.ndarray, info: Mapping[str, Any]) -> None:
        self.server.request(
            self.deadline, "reset", np.asarray(obs, dtype=np.float32).tobytes(), public(dict(info))
        )

    def act(self, obs: np.ndarray, info: Mapping[str, Any] | None = None) -> np.ndarray:
        self.send_act(obs, info)
        return self.receive_act()

    def send_act(self, obs: np.ndarray, info: Mapping[str, Any] | None = None) -> None:
        """The first half of :meth:`act`: the observation is on its way, the strategy thinks while the caller
        does something else (the runner steps another trial's env); :meth:`receive_act` takes the action."""
        self.server.send(
            self.deadline, "act", np.asarray(obs, dtype=np.float32).tobytes(), public(dict(info or {}))
        )

    def receive_act(self, wait: float | None = None) -> np.ndarray:
        """The action for the observation :meth:`send_act` sent (waiting for it up to ``wait`` seconds,
        default :data:`TIMEOUT`), checked.

        Raises:
            StrategyError: the process failed, did not answer in time, or answered something that is not a
                finite action.
        """
        reply = self.server._reply("act", self.deadline, wait)
        if len(reply) != 8 * ACTION_SIZE:
            self.server.close()  # out of step with the protocol: never read from it again
            raise StrategyError(
                f"the strategy answered {len(reply)} bytes, not an action of {ACTION_SIZE} floats"
            )
        action = np.frombuffer(reply, dtype=np.float64).copy()
        if not np.all(np.isfinite(action)):
            raise StrategyError(f"the strategy's action is not finite: {action}")
        return action

    def answered(self) -> bool:
        """Whether the action for the observation :meth:`send_act` sent is waiting (no waiting)."""
        return self.server.answered()

    def fileno(self) -> int:
        """The pipe's descriptor, readable once an answer waits (to ``poll`` several strategies at once)."""
        return self.server.conn.fileno()

    def close(self) -> None:
        """End the strategy's process (reaped in the background)."""
        self.server.close(wait=False)


def probe_strategy(name: str) -> dict[str, Any]:
    """Construct strategy ``name`` once in its confined process (before a run, so that a name that cannot be
    imported or constructed is an error of the run, not 100 failed trials). Returns its boundary.

    Raises:
        StrategyError: the strategy cannot be constructed there (the message says why).
    """
    strategy = IsolatedStrategy(name, 0, deadline=time.monotonic() + 2 * TIMEOUT)
    try:
        return strategy.boundary
    finally:
        strategy.server.close()
        close_spare()  # no thread of this process may be starting one when a pool forks
