"""The tasks as ``dm_env`` environments (DeepMind's interface: Acme, dm_control-style agents).

    from connector_envs.dm import AssemblyDmEnv
    env = AssemblyDmEnv("plane", operation=9, seed=0)
    timestep = env.reset()
    while not timestep.last():
        timestep = env.step(policy(timestep.observation))

The same simulation as :class:`~connector_envs.env.AssemblyEnv` (its keyword arguments pass through), with
dm_env's conventions: observations are a dict of the named channels of
:data:`~connector_envs.contract.OBSERVATION_STRUCTURE` (float32), the first step of an episode has no
reward, and an operation that runs out of its step budget ends with discount 1 (a truncation, the episode
could have gone on), as does a simulator fault, while an operation whose connections all fasten ends with
discount 0, whether or not it meets the success thresholds. Episode ``k`` resets with seed ``seed + k``. The
ground truth stays where the Gymnasium env keeps it (``env.gym_env.unwrapped``), never in the timestep.

Needs the ``dm`` extra (``pip install 'connector-envs[dm]'``).
"""

from __future__ import annotations

from collections import OrderedDict
from typing import Any

import dm_env
import numpy as np
from dm_env import specs

from .contract import ACTION_SIZE, OBS, OBS_BOUND, OBSERVATION_STRUCTURE
from .env import AssemblyEnv

#: Where each named channel lies in the Gymnasium observation (a slice, also for the one-element flags).
CHANNELS: dict[str, slice] = {
    name: (lambda at: at if isinstance(at, slice) else slice(at, at + 1))(getattr(OBS, name))
    for name in OBSERVATION_STRUCTURE
}


class AssemblyDmEnv(dm_env.Environment):
    """A task (or one of its operations) behind the ``dm_env.Environment`` interface.

    Args:
        task: A shipped task's name or a task folder (as :class:`~connector_envs.env.AssemblyEnv`).
        seed: Seed of the first episode; episode ``k`` resets with ``seed + k``.
        **kwargs: Passed to :class:`~connector_envs.env.AssemblyEnv` (``operation``, ``perturbation``, ...).
    """

    def __init__(self, task: str = "chair", seed: int = 0, **kwargs: Any):
        self.gym_env = AssemblyEnv(task, **kwargs)
        self._seed = int(seed)
        self._episodes = 0
        self._needs_reset = True
        self._obs_spec = OrderedDict(
            (name, specs.BoundedArray((size,), np.float32, -OBS_BOUND[at], OBS_BOUND[at], name))
            for (name, size), at in zip(OBSERVATION_STRUCTURE.items(), CHANNELS.values(), strict=True)
        )

    def _observation(self, obs: np.ndarray) -> OrderedDict[str, np.ndarray]:
        return OrderedDict((name, obs[at].astype(np.float32)) for name, at in CHANNELS.items())

    def reset(self) -> dm_env.TimeStep:
        obs, _ = self.gym_env.reset(seed=self._seed + self._episodes)
        self._episodes += 1
        self._needs_reset = False
        return dm_env.restart(self._observation(obs))

    def step(self, action: np.ndarray) -> dm_env.TimeStep:
        if self._needs_reset:  # dm_env: a step after the last one starts a new episode
            return self.reset()
        obs, reward, terminated, truncated, _ = self.gym_env.step(np.asarray(action, dtype=np.float32))
        observation = self._observation(obs)
        if terminated:
            self._needs_reset = True
            return dm_env.termination(float(reward), observation)
        if truncated:
            self._needs_reset = True
            return dm_env.truncation(float(reward), observation)
        return dm_env.transition(float(reward), observation)

    def observation_spec(self) -> OrderedDict[str, specs.BoundedArray]:
        return self._obs_spec

    def action_spec(self) -> specs.BoundedArray:
        return specs.BoundedArray((ACTION_SIZE,), np.float32, -1.0, 1.0, "action")

    def reward_spec(self) -> specs.Array:
        return specs.Array((), np.float64, "reward")

    def close(self) -> None:
        self.gym_env.close()
