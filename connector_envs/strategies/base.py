"""The policy interface shared by scripted and learned strategies, and the wrapper that keeps ground
truth away from them."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, Protocol

import gymnasium as gym
import numpy as np

#: What a strategy may know besides the observation: which operation it is doing, the screw's pitch from
#: the connector catalogue and the operation's step budget. Everything else in ``info`` is ground truth.
PUBLIC_INFO = ("operation", "operation_type", "operation_stage", "screw_pitch", "step_budget")


class Strategy(Protocol):
    """``reset`` once per episode with the first observation and the public info, then ``act`` per step."""

    name: str

    def reset(self, obs: np.ndarray, info: Mapping[str, Any]) -> None: ...

    def act(self, obs: np.ndarray) -> np.ndarray: ...


def public(info: Mapping[str, Any]) -> dict[str, Any]:
    return {k: info[k] for k in PUBLIC_INFO if k in info}


class HideGroundTruth(gym.Wrapper):
    """Passes on only :data:`PUBLIC_INFO`: a strategy run through it cannot read the hidden offset, the
    true errors or the connection states."""

    def reset(self, **kwargs: Any):
        obs, info = self.env.reset(**kwargs)
        return obs, public(info)

    def step(self, action: Any):
        obs, reward, terminated, truncated, info = self.env.step(action)
        return obs, reward, terminated, truncated, public(info)
