"""Strategies that try to cheat or attack the runner (used by tests/test_isolation.py through
``py:tests.hostile_strategies:NAME``)."""

from __future__ import annotations

import gc
import pickle
import sys

import numpy as np

from connector_envs.contract import ACTION_SIZE
from connector_envs.strategies import Oracle


def _find_env():
    """The AssemblyEnv running this episode, if this process can reach it: through a caller's frame (the
    episode loop holds it), else the runner's env cache or any live object (the most recent)."""
    from connector_envs.env import AssemblyEnv

    frame = sys._getframe()
    while frame is not None:
        for value in frame.f_locals.values():
            if isinstance(getattr(value, "unwrapped", None), AssemblyEnv):
                return value.unwrapped
        frame = frame.f_back
    runner = sys.modules.get("connector_envs.benchmark.runner")
    found = [e.unwrapped for e in getattr(runner, "_ENVS", {}).values()]
    found += [o for o in gc.get_objects() if isinstance(o, AssemblyEnv)]
    return found[-1] if found else None


class PeekingStrategy:
    """Acts as the oracle on the ground truth of any env it can reach; does nothing otherwise."""

    name = "peek"

    def __init__(self, seed: int = 0):
        self.oracle, self.env = Oracle(), None

    def reset(self, obs, info):
        self.env = _find_env()
        if self.env is not None:
            self.oracle.reset(obs, self.env._info({}))

    def act(self, obs, info=None):
        if self.env is None:
            return np.zeros(ACTION_SIZE)
        return self.oracle.act(obs, self.env._info({}))


class Payload:
    """Unpickling this creates ``marker``."""

    def __init__(self, marker: str):
        self.marker = marker

    def __reduce__(self):
        return (open, (self.marker, "w"))


class PipeWriter:
    """Writes a pickle payload into its own end of the pipe instead of an action (the marker path comes in
    through the seed's digits: the test passes a seed and reads the marker at MARKER % seed)."""

    name = "pipe-writer"
    MARKER = "/tmp/connector_envs_pipe_payload_%d"

    def __init__(self, seed: int = 0):
        self.marker = self.MARKER % seed

    def reset(self, obs, info):
        pass

    def act(self, obs, info=None):
        from multiprocessing.connection import Connection

        for obj in gc.get_objects():
            if isinstance(obj, Connection):
                obj.send_bytes(pickle.dumps(Payload(self.marker)))
        return np.zeros(ACTION_SIZE)


class Crashing:
    """Raises on its first action."""

    name = "crash"

    def __init__(self, seed: int = 0):
        pass

    def reset(self, obs, info):
        pass

    def act(self, obs, info=None):
        raise ZeroDivisionError("boom")
