"""The one controller interface (scripted, reference and learned strategies alike), the wrapper that
keeps ground truth away from them, and the episode loop every caller uses."""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from typing import Any, Protocol

import gymnasium as gym
import numpy as np

from ..contract import ACTION_SIZE, MAX_TRANSLATION, MAX_YAW, PUBLIC_INFO, public

__all__ = [
    "PUBLIC_INFO",
    "Episode",
    "HideGroundTruth",
    "Step",
    "Strategy",
    "public",
    "run_episode",
    "screw_pitch",
    "screw_turn",
]


class Strategy(Protocol):
    """A controller: ``reset`` once per episode with the first observation and info, then ``act`` per
    step with the latest ones. Under the benchmark protocol ``info`` holds only :data:`PUBLIC_INFO`; a
    strategy with ``privileged = True`` (the oracle) needs the env's full info and is never ranked."""

    name: str

    def reset(self, obs: np.ndarray, info: Mapping[str, Any]) -> None: ...

    def act(self, obs: np.ndarray, info: Mapping[str, Any]) -> np.ndarray: ...


class HideGroundTruth(gym.Wrapper):
    """Passes on only :data:`PUBLIC_INFO`: a strategy run through it cannot read the hidden offset, the
    true errors or the connection states."""

    def reset(self, **kwargs: Any):
        obs, info = self.env.reset(**kwargs)
        return obs, public(info)

    def step(self, action: Any):
        obs, reward, terminated, truncated, info = self.env.step(action)
        return obs, reward, terminated, truncated, public(info)


@dataclass(frozen=True)
class Step:
    """One control step of an :class:`Episode`: the action sent and what the env returned."""

    action: Any
    obs: np.ndarray
    reward: float
    terminated: bool
    truncated: bool
    info: dict[str, Any]

    @property
    def done(self) -> bool:
        return bool(self.terminated or self.truncated)


class Episode:
    """One episode of ``strategy`` on ``env``, the loop every caller shares (the leaderboard's trials,
    videos, demonstrations, the viewer): constructing it resets the env (``seed``) and the strategy;
    iterating it steps until the episode ends or ``max_steps`` steps have run. ``obs`` and ``info`` are
    the latest ones (the reset's before the first step). ``action_dtype`` casts each action before it is
    sent (a dataset stores what the env got); ``None`` sends the strategy's action unchanged."""

    def __init__(
        self,
        env: gym.Env,
        strategy: Strategy,
        seed: int | None = None,
        max_steps: int | None = None,
        action_dtype: Any = None,
    ) -> None:
        self.env, self.strategy, self.max_steps, self.action_dtype = env, strategy, max_steps, action_dtype
        self.obs, self.info = env.reset(seed=seed)
        strategy.reset(self.obs, self.info)
        self.steps, self.done = 0, False

    def __iter__(self) -> Iterator[Step]:
        while not self.done and (self.max_steps is None or self.steps < self.max_steps):
            action = self.strategy.act(self.obs, self.info)
            if self.action_dtype is not None:
                action = np.asarray(action, dtype=self.action_dtype)
            obs, reward, terminated, truncated, info = self.env.step(action)
            self.obs, self.info, self.steps = obs, info, self.steps + 1
            step = Step(action, obs, float(reward), bool(terminated), bool(truncated), info)
            self.done = step.done
            yield step


class EachOperation:
    """A per-operation strategy on a whole-assembly episode (the assembly track): reset at the start of every
    operation (when the public ``info["operation"]`` changes), as if each were an episode of its own."""

    def __init__(self, strategy: Strategy) -> None:
        self.strategy = strategy
        self.operation: Any = None

    def reset(self, obs: np.ndarray, info: Mapping[str, Any]) -> None:
        self.operation = info.get("operation")
        self.strategy.reset(obs, info)

    def act(self, obs: np.ndarray, info: Mapping[str, Any]) -> np.ndarray:
        if info.get("operation") != self.operation:
            self.reset(obs, info)
        return self.strategy.act(obs, info)


def run_episode(
    env: gym.Env, strategy: Strategy, seed: int | None = None, max_steps: int | None = None
) -> tuple[int, dict[str, Any]]:
    """Run one episode of ``strategy`` on ``env``; returns the number of steps and the last info."""
    episode = Episode(env, strategy, seed=seed, max_steps=max_steps)
    for _ in episode:
        pass
    return episode.steps, episode.info


#: The pitch assumed where the public info gives none (the shipped tasks' screws: 1.8 mm).
DEFAULT_SCREW_PITCH = 0.0018


def screw_pitch(info: Mapping[str, Any]) -> float:
    """The held screw's thread pitch (m) from the public info."""
    return float(info.get("screw_pitch", 0.0) or DEFAULT_SCREW_PITCH)


def screw_turn(pitch: float) -> np.ndarray:
    """Turn an engaged screw home: clockwise seen from above at full yaw, descending at its pitch plus a
    light push."""
    a = np.zeros(ACTION_SIZE)
    a[5] = -1.0
    a[2] = -(MAX_YAW * pitch / (2 * np.pi)) / MAX_TRANSLATION - 0.1
    return a
