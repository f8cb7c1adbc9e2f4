"""Many envs in a few processes: each worker process steps a group of envs per message.

Stable-Baselines3's ``SubprocVecEnv`` gives every env a process of its own and crosses a pipe per env and
step, so a rollout waits on one round trip per env and step; its ``DummyVecEnv`` steps every env in the
learner's process, one core. :class:`GroupedSubprocVecEnv` splits the envs into one group per core, the
first stepped in the learner's own process and each other one in a worker process: one message per worker
and step carries the group's actions and brings back its observations, rewards, dones and infos, and the
learner steps its own group meanwhile (a learner that only waited would make one process more than
cores). The semantics are ``DummyVecEnv``'s (auto-reset with ``terminal_observation`` in the info,
``reset_infos``, seeds and options per env), env by env: the same envs and seeds give the same rollouts
(tested).

:class:`FreshInfoDummyVecEnv` is ``DummyVecEnv`` without its deep copy of every step's infos: this
project's env builds its info afresh at every step and keeps nothing of it, so the copy (7-10 % of a PPO
rollout's time on the plane's dowel: ``benchmarks/rl_speed.py``) protects nothing. Each group of the subprocess one is one.
"""

from __future__ import annotations

import multiprocessing as mp
from collections.abc import Callable, Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from stable_baselines3.common.vec_env import DummyVecEnv
from stable_baselines3.common.vec_env.base_vec_env import (
    CloudpickleWrapper,
    VecEnv,
    VecEnvIndices,
    VecEnvObs,
    VecEnvStepReturn,
)


class FreshInfoDummyVecEnv(DummyVecEnv):
    """``DummyVecEnv`` (every env in this process, stepped in turn) that hands out the envs' own info
    dicts instead of deep copies of them; for envs that build a new info at every step (this project's:
    the env, :class:`~connector_envs.rl.inputs.PolicyInputWrapper` and SB3's ``Monitor`` do)."""

    def step_wait(self) -> VecEnvStepReturn:
        for i, env in enumerate(self.envs):
            obs, self.buf_rews[i], terminated, truncated, self.buf_infos[i] = env.step(self.actions[i])
            self.buf_dones[i] = terminated or truncated
            self.buf_infos[i]["TimeLimit.truncated"] = truncated and not terminated  # SB3's VecEnv API
            if self.buf_dones[i]:
                self.buf_infos[i]["terminal_observation"] = obs
                obs, self.reset_infos[i] = env.reset()
            self._save_obs(i, obs)
        return self._obs_from_buf(), np.copy(self.buf_rews), np.copy(self.buf_dones), list(self.buf_infos)


def _handle(group: FreshInfoDummyVecEnv, cmd: str, data: Any) -> Any:
    """Carry out one of the learner's commands on a group of envs; its reply."""
    if cmd == "step":
        group.step_async(data)
        return group.step_wait()
    if cmd == "reset":
        group._seeds, group._options = data  # this group's share of the learner's
        obs = group.reset()
        return obs, group.reset_infos
    if cmd == "spaces":
        return group.observation_space, group.action_space
    if cmd == "env_method":
        name, args, kwargs, indices = data
        return group.env_method(name, *args, indices=indices, **kwargs)
    if cmd == "get_attr":
        return group.get_attr(data[0], data[1])
    if cmd == "set_attr":
        return group.set_attr(data[0], data[1], data[2])
    if cmd == "is_wrapped":
        return group.env_is_wrapped(data[0], data[1])
    raise ValueError(f"unknown command {cmd!r}")


def _serve(remote: Any, parent_remote: Any, fns: CloudpickleWrapper) -> None:
    """A worker: a :class:`FreshInfoDummyVecEnv` over its group's envs, driven by the learner's messages."""
    parent_remote.close()
    group = FreshInfoDummyVecEnv(fns.var)
    try:
        while True:
            try:
                cmd, data = remote.recv()
            except EOFError:
                break
            if cmd == "close":
                break
            remote.send(_handle(group, cmd, data))
    except KeyboardInterrupt:
        pass
    finally:
        group.close()
        remote.close()


class _LocalGroup:
    """A group of envs in the learner's own process, behind a worker's ``send`` / ``recv``: a command is
    carried out when its reply is asked for, after the workers have been sent theirs, so the learner steps
    its group while they step theirs."""

    def __init__(self, fns: list[Callable[[], gym.Env]]):
        self.group = FreshInfoDummyVecEnv(fns)
        self._pending: tuple[str, Any] | None = None

    def send(self, message: tuple[str, Any]) -> None:
        if message[0] == "close":
            self.group.close()
        else:
            self._pending = message

    def recv(self) -> Any:
        assert self._pending is not None, "recv without a command"
        (cmd, data), self._pending = self._pending, None
        return _handle(self.group, cmd, data)


class GroupedSubprocVecEnv(VecEnv):
    """``len(env_fns)`` envs in ``workers`` groups, each stepped by a process of its own per message (the
    first by the learner's process itself, unless ``local_group`` is False).

    Args:
        env_fns: functions that each make one env (as for ``SubprocVecEnv``).
        workers: how many groups (default: one per CPU, at most one per env); env ``i`` is in group
            ``i * workers // len(env_fns)`` (contiguous groups of nearly equal size).
        local_group: the first group steps in the learner's own process (default), which would otherwise
            wait while the workers step: one process per core in all, not one more than the cores.
        start_method: multiprocessing's (default ``forkserver`` where available, else ``spawn``).

    Raises:
        ValueError: no env, or ``workers`` below 1.
    """

    def __init__(
        self,
        env_fns: Sequence[Callable[[], gym.Env]],
        workers: int | None = None,
        local_group: bool = True,
        start_method: str | None = None,
    ):
        n = len(env_fns)
        if n < 1:
            raise ValueError("GroupedSubprocVecEnv needs at least one env")
        workers = min(n, workers if workers is not None else (mp.cpu_count() or 1))
        if workers < 1:
            raise ValueError(f"workers must be at least 1, got {workers}")
        self._owner = np.array([i * workers // n for i in range(n)])
        self._groups = [np.flatnonzero(self._owner == w) for w in range(workers)]
        if start_method is None:
            start_method = "forkserver" if "forkserver" in mp.get_all_start_methods() else "spawn"
        ctx = mp.get_context(start_method)
        self._links: list[Any] = []
        self._processes = []
        for w, group in enumerate(self._groups):
            if w == 0 and local_group:
                self._links.append(_LocalGroup([env_fns[i] for i in group]))
                continue
            remote, worker_remote = ctx.Pipe()
            fns = CloudpickleWrapper([env_fns[i] for i in group])
            process = ctx.Process(target=_serve, args=(worker_remote, remote, fns), daemon=True)
            process.start()
            worker_remote.close()
            self._links.append(remote)
            self._processes.append(process)
        self._links[0].send(("spaces", None))
        observation_space, action_space = self._links[0].recv()
        super().__init__(n, observation_space, action_space)
        self.closed = False

    # ---- stepping ------------------------------------------------------------------------------------
    def step_async(self, actions: np.ndarray) -> None:
        actions = np.asarray(actions)
        for remote, group in zip(self._links, self._groups, strict=True):
            remote.send(("step", actions[group]))  # the learner's own group steps when step_wait asks

    def step_wait(self) -> VecEnvStepReturn:
        parts = [remote.recv() for remote in self._links]
        obs = _stack([p[0] for p in parts])
        rewards = np.concatenate([p[1] for p in parts])
        dones = np.concatenate([p[2] for p in parts])
        infos: list[dict] = [info for p in parts for info in p[3]]
        return obs, rewards, dones, infos

    def reset(self) -> VecEnvObs:
        for remote, group in zip(self._links, self._groups, strict=True):
            remote.send(("reset", ([self._seeds[i] for i in group], [self._options[i] for i in group])))
        parts = [remote.recv() for remote in self._links]
        self.reset_infos = [info for _, infos in parts for info in infos]
        self._reset_seeds()
        self._reset_options()
        return _stack([obs for obs, _ in parts])

    def close(self) -> None:
        if self.closed:
            return
        for remote in reversed(self._links):  # the workers first, the learner's own group last
            try:
                remote.send(("close", None))
            except (BrokenPipeError, OSError):
                pass
        for process in self._processes:
            process.join(timeout=10)
            if process.is_alive():
                process.terminate()
        self.closed = True

    # ---- the envs' attributes and methods, by index --------------------------------------------------
    def _by_worker(self, indices: VecEnvIndices) -> list[tuple[int, list[int]]]:
        """(worker, that worker's local indices) for the envs ``indices`` names, in worker order."""
        wanted = self._get_indices(indices)
        out: dict[int, list[int]] = {}
        for i in wanted:
            w = int(self._owner[i])
            out.setdefault(w, []).append(int(i - self._groups[w][0]))
        return sorted(out.items())

    def _ask(self, cmd: str, make: Callable[[list[int]], tuple], indices: VecEnvIndices) -> list[Any]:
        asked = self._by_worker(indices)
        for w, local in asked:
            self._links[w].send((cmd, make(local)))
        return [value for w, _ in asked for value in self._links[w].recv()]

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        return self._ask("get_attr", lambda local: (attr_name, local), indices)

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        for w, local in self._by_worker(indices):
            self._links[w].send(("set_attr", (attr_name, value, local)))
            self._links[w].recv()

    def env_method(
        self, method_name: str, *method_args, indices: VecEnvIndices = None, **method_kwargs
    ) -> list[Any]:
        return self._ask(
            "env_method", lambda local: (method_name, method_args, method_kwargs, local), indices
        )

    def env_is_wrapped(self, wrapper_class: type[gym.Wrapper], indices: VecEnvIndices = None) -> list[bool]:
        return self._ask("is_wrapped", lambda local: (wrapper_class, local), indices)

    def get_images(self) -> Sequence[np.ndarray | None]:
        raise NotImplementedError("GroupedSubprocVecEnv does not render; use DummyVecEnv to record videos")


def _stack(parts: list[Any]) -> Any:
    """The groups' observations as one batch (arrays, or dicts of arrays for Dict spaces)."""
    if isinstance(parts[0], dict):
        return {k: np.concatenate([p[k] for p in parts]) for k in parts[0]}
    return np.concatenate(parts)
