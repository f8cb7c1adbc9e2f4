"""Strategies by name, and strategies run in a separate process that sees only what the protocol allows.

:func:`make_strategy` builds a strategy from its leaderboard name: a scripted one (``grid``, ...), a saved
policy (``policy:PATH/model.zip``) or any class a user brings (``py:package.module:Class``, constructed with
``seed=``).

:class:`IsolatedStrategy` runs it in a child process started with ``spawn`` (a fresh interpreter: no copy
of the runner's memory, so no env, no cached env and no caller's frame is reachable from it). The pipe
protocol is small: the parent sends ``("new", name, seed)``, ``("reset", obs, public_info)`` and
``("act", obs, public_info)``; the child answers with raw bytes only, a tag byte and its payload (``b"O"``
ok, ``b"A"`` + an action as float64 bytes, ``b"E"`` + an error message), so the parent never unpickles
anything the strategy's process made.
One child per runner process serves its trials one after another (a new strategy object per trial).
"""

from __future__ import annotations

import importlib
import multiprocessing
import os
from collections.abc import Mapping
from typing import Any

import numpy as np

from ..contract import ACTION_SIZE, public
from .search import STRATEGIES

#: Seconds a child may take to answer one message before it is killed (a hung strategy fails its trial).
TIMEOUT = 60.0


class StrategyError(RuntimeError):
    """The strategy's process failed, hung or answered something that is not an action."""


#: The strategy names a leaderboard takes, as error messages list them.
VALID_NAMES = f"{', '.join(STRATEGIES)}, policy:PATH/model.zip, policy:NAME (shipped) or py:module:Class"


def is_strategy_name(name: str) -> bool:
    """A scripted strategy's name, ``policy:PATH`` or ``py:module:Class``."""
    return (
        name in STRATEGIES or name.startswith("policy:") or (name.startswith("py:") and name.count(":") == 2)
    )


def make_strategy(name: str, seed: int) -> Any:
    """A fresh strategy by leaderboard name, seeded.

    Raises:
        KeyError: not a valid name (the message lists the valid ones).
        FileNotFoundError: ``policy:PATH`` names no file.
        ImportError / AttributeError: ``py:module:Class`` cannot be imported.
    """
    if name in STRATEGIES:
        return STRATEGIES[name](seed=seed)
    if name.startswith("policy:"):
        from .learned import TrainedPolicy

        return TrainedPolicy(name.removeprefix("policy:"), seed=seed)
    if not is_strategy_name(name):
        raise KeyError(f"unknown strategy {name!r}; valid: {VALID_NAMES}")
    module, cls = name.removeprefix("py:").split(":")
    return getattr(importlib.import_module(module), cls)(seed=seed)


def _serve(conn: Any) -> None:  # pragma: no cover - runs in the child process
    # one observation at a time gains nothing from parallel math, and torch's default thread pool beside
    # other busy processes costs ~10x per step (a learned policy: 14 ms -> 1.4 ms on 2 loaded cores); set
    # before anything imports torch here
    for var in ("OMP_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ[var] = "1"
    strategy = None
    while True:
        try:
            msg = conn.recv()
        except EOFError:
            return
        try:
            kind = msg[0]
            if kind == "new":
                strategy = make_strategy(msg[1], msg[2])
                conn.send_bytes(b"O")
            elif kind == "reset":
                assert strategy is not None, "reset before new"
                strategy.reset(np.frombuffer(msg[1], dtype=np.float32).copy(), msg[2])
                conn.send_bytes(b"O")
            elif kind == "act":
                assert strategy is not None, "act before new"
                action = strategy.act(np.frombuffer(msg[1], dtype=np.float32).copy(), msg[2])
                conn.send_bytes(b"A" + np.asarray(action, dtype=np.float64).tobytes())
            elif kind == "stop":
                return
        except Exception as exc:  # the parent turns it into a StrategyError
            conn.send_bytes(b"E" + f"{type(exc).__name__}: {exc}".encode()[:2000])


class StrategyServer:
    """One child process that runs strategies for this process (started on first use)."""

    def __init__(self) -> None:
        ctx = multiprocessing.get_context("spawn")
        self.conn, child = ctx.Pipe()
        self.process = ctx.Process(target=_serve, args=(child,), daemon=True)
        self.process.start()
        self.owner = os.getpid()  # a forked worker inherits this object but may not use its child
        child.close()

    def request(self, *msg: Any) -> bytes:
        try:
            self.conn.send(msg)
            if not self.conn.poll(TIMEOUT):
                self.close()
                raise StrategyError(f"the strategy did not answer {msg[0]!r} within {TIMEOUT:g} s")
            reply = self.conn.recv_bytes()
        except (EOFError, OSError, BrokenPipeError) as exc:
            self.close()
            raise StrategyError(f"the strategy's process died ({exc!r})") from exc
        tag, payload = reply[:1], reply[1:]
        if tag == b"E":
            raise StrategyError(payload.decode(errors="replace"))
        if tag not in (b"O", b"A") or (tag == b"A") != (msg[0] == "act"):
            self.close()  # out of step with the protocol: never read from it again
            raise StrategyError(f"the strategy answered {msg[0]!r} with something that is not an action")
        return payload

    @property
    def alive(self) -> bool:
        return self.process.is_alive()

    def close(self) -> None:
        if self.process.is_alive():
            self.process.kill()
        self.process.join(timeout=5)
        self.conn.close()


_SERVER: StrategyServer | None = None


def _server() -> StrategyServer:
    global _SERVER
    if _SERVER is None or _SERVER.owner != os.getpid() or not _SERVER.alive:
        _SERVER = StrategyServer()
    return _SERVER


class IsolatedStrategy:
    """The strategy ``name`` (seeded) running in this process's :class:`StrategyServer`: it receives the
    observation and :data:`~connector_envs.contract.PUBLIC_INFO` only, and its actions are checked
    (shape, finite) before they reach the env."""

    privileged = False

    def __init__(self, name: str, seed: int = 0):
        if not is_strategy_name(name):
            raise KeyError(f"unknown strategy {name!r}; valid: {VALID_NAMES}")
        self.name = name
        self.server = _server()
        self.server.request("new", name, seed)

    def reset(self, obs: np.ndarray, info: Mapping[str, Any]) -> None:
        self.server.request("reset", np.asarray(obs, dtype=np.float32).tobytes(), public(dict(info)))

    def act(self, obs: np.ndarray, info: Mapping[str, Any] | None = None) -> np.ndarray:
        reply = self.server.request(
            "act", np.asarray(obs, dtype=np.float32).tobytes(), public(dict(info or {}))
        )
        if len(reply) != 8 * ACTION_SIZE:
            self.server.close()  # out of step with the protocol: never read from it again
            raise StrategyError(
                f"the strategy answered {len(reply)} bytes, not an action of {ACTION_SIZE} floats"
            )
        action = np.frombuffer(reply, dtype=np.float64).copy()
        if not np.all(np.isfinite(action)):
            raise StrategyError(f"the strategy's action is not finite: {action}")
        return action
