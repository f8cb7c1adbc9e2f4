"""Many envs in a few processes: each worker process steps a group of envs per message.

Stable-Baselines3's ``SubprocVecEnv`` gives every env a process of its own and crosses a pipe per env and
step, so a rollout waits on one round trip per env and step; its ``DummyVecEnv`` steps every env in the
learner's process, one core. :class:`GroupedSubprocVecEnv` splits the envs into ``workers`` groups (one per
core), each a ``DummyVecEnv`` in a process of its own: one message per group and step carries the group's
actions and brings back its observations, rewards, dones and infos, while the learner's process only runs
the policy. The semantics are ``DummyVecEnv``'s (auto-reset with ``terminal_observation`` in the info,
``reset_infos``, seeds and options per env), env by env: the same envs and seeds give the same rollouts
(tested).

:class:`FreshInfoDummyVecEnv` is ``DummyVecEnv`` without its deep copy of every step's infos: this
project's env builds its info afresh at every step and keeps nothing of it, so the copy (a fifth of a
wrapped env step's time on the plane's dowel) protects nothing. Each group of the subprocess one is one.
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
            if cmd == "step":
                group.step_async(data)
                remote.send(group.step_wait())
            elif cmd == "reset":
                group._seeds, group._options = data  # this group's share of the learner's
                obs = group.reset()
                remote.send((obs, group.reset_infos))
            elif cmd == "spaces":
                remote.send((group.observation_space, group.action_space))
            elif cmd == "env_method":
                name, args, kwargs, indices = data
                remote.send(group.env_method(name, *args, indices=indices, **kwargs))
            elif cmd == "get_attr":
                remote.send(group.get_attr(data[0], data[1]))
            elif cmd == "set_attr":
                remote.send(group.set_attr(data[0], data[1], data[2]))
            elif cmd == "is_wrapped":
                remote.send(group.env_is_wrapped(data[0], data[1]))
            elif cmd == "close":
                break
            else:
                raise ValueError(f"unknown command {cmd!r}")
    except KeyboardInterrupt:
        pass
    finally:
        group.close()
        remote.close()


class GroupedSubprocVecEnv(VecEnv):
    """``len(env_fns)`` envs in ``workers`` processes, each stepping its group of envs per message.

    Args:
        env_fns: functions that each make one env (as for ``SubprocVecEnv``).
        workers: how many processes (default: one per CPU, at most one per env); env ``i`` lives in
            worker ``i * workers // len(env_fns)`` (contiguous groups of nearly equal size).
        start_method: multiprocessing's (default ``forkserver`` where available, else ``spawn``).

    Raises:
        ValueError: no env, or ``workers`` below 1.
    """

    def __init__(
        self,
        env_fns: Sequence[Callable[[], gym.Env]],
        workers: int | None = None,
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
        self._remotes, self._processes = [], []
        for group in self._groups:
            remote, worker_remote = ctx.Pipe()
            fns = CloudpickleWrapper([env_fns[i] for i in group])
            process = ctx.Process(target=_serve, args=(worker_remote, remote, fns), daemon=True)
            process.start()
            worker_remote.close()
            self._remotes.append(remote)
            self._processes.append(process)
        self._remotes[0].send(("spaces", None))
        observation_space, action_space = self._remotes[0].recv()
        super().__init__(n, observation_space, action_space)
        self._actions: np.ndarray | None = None
        self.closed = False

    # ---- stepping ------------------------------------------------------------------------------------
    def step_async(self, actions: np.ndarray) -> None:
        actions = np.asarray(actions)
        for remote, group in zip(self._remotes, self._groups, strict=True):
            remote.send(("step", actions[group]))

    def step_wait(self) -> VecEnvStepReturn:
        parts = [remote.recv() for remote in self._remotes]
        obs = _stack([p[0] for p in parts])
        rewards = np.concatenate([p[1] for p in parts])
        dones = np.concatenate([p[2] for p in parts])
        infos: list[dict] = [info for p in parts for info in p[3]]
        return obs, rewards, dones, infos

    def reset(self) -> VecEnvObs:
        for remote, group in zip(self._remotes, self._groups, strict=True):
            remote.send(("reset", ([self._seeds[i] for i in group], [self._options[i] for i in group])))
        parts = [remote.recv() for remote in self._remotes]
        self.reset_infos = [info for _, infos in parts for info in infos]
        self._reset_seeds()
        self._reset_options()
        return _stack([obs for obs, _ in parts])

    def close(self) -> None:
        if self.closed:
            return
        for remote in self._remotes:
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
            self._remotes[w].send((cmd, make(local)))
        return [value for w, _ in asked for value in self._remotes[w].recv()]

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        return self._ask("get_attr", lambda local: (attr_name, local), indices)

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        for w, local in self._by_worker(indices):
            self._remotes[w].send(("set_attr", (attr_name, value, local)))
            self._remotes[w].recv()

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
