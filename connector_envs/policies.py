"""Reference policies that check the benchmark measures search (DESIGN.md §3).

* :class:`OraclePolicy` reads the ground truth in ``info`` (the true error of the held attachment and
  of the held component's orientation): it knows the hidden offset, so it must succeed nearly always.
* :class:`BelievedTargetPolicy` sees only the observation and moves straight to the believed target:
  it must fail whenever the hidden offset exceeds the clearance.

Both turn screws the same way once engaged: clockwise seen from above (negative yaw), descending at the
thread's pitch plus a light push.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from .env import MAX_TILT, MAX_TRANSLATION, MAX_YAW

#: Hover height above the target before the final descent (m), and alignment needed to descend (m).
HOVER = 0.003
ALIGNED = 0.08e-3
GAIN = 0.5


def screw_turn(pitch: float) -> np.ndarray:
    """Turn an engaged screw home: clockwise seen from above at full yaw, descending at its pitch plus a
    light push."""
    a = np.zeros(6)
    a[5] = -1.0
    a[2] = -(MAX_YAW * pitch / (2 * np.pi)) / MAX_TRANSLATION - 0.1
    return a


def _approach(error: np.ndarray) -> np.ndarray:
    """Centre over the target, hover, then descend once aligned (or once already in)."""
    a = np.zeros(6)
    a[:2] = np.clip(-GAIN * error[:2] / MAX_TRANSLATION, -1, 1)
    aligned = np.linalg.norm(error[:2]) < ALIGNED
    if (error[2] < HOVER + 0.0005 and aligned) or error[2] < 0.0005:
        a[2] = -0.5
    else:
        a[2] = np.clip(-(error[2] - HOVER) / MAX_TRANSLATION, -1, 1)
    return a


class OraclePolicy:
    """Knows the truth (from ``info``): the validity check that the task is solvable."""

    def act(self, obs: np.ndarray, info: Mapping[str, Any]) -> np.ndarray:
        if obs[22] > 0.5:
            return screw_turn(float(info["screw_pitch"]))
        a = _approach(np.asarray(info["held_attachment_error"], dtype=float))
        a[3:6] = np.clip(
            GAIN * np.asarray(info["held_rotation_error"]) / np.array([MAX_TILT, MAX_TILT, MAX_YAW]), -1, 1
        )
        return a


class BelievedTargetPolicy:
    """Goes straight for the believed target (observation only): the validity check that the hidden
    offset really has to be searched for. ``pitch`` is the screw's catalogue pitch (public)."""

    def __init__(self, pitch: float = 0.0018):
        self.pitch = pitch

    def act(self, obs: np.ndarray, info: Mapping[str, Any] | None = None) -> np.ndarray:
        if obs[22] > 0.5:
            return screw_turn(self.pitch)
        a = _approach(np.asarray(obs[:3], dtype=float))
        a[3:5] = np.clip(-GAIN * obs[3:5] / MAX_TILT, -1, 1)
        return a


def run_operation(env: Any, policy: Any, seed: int, max_steps: int = 10_000) -> dict[str, Any]:
    """Run one episode of a single-operation env with ``policy.act(obs, info)``; returns the last info."""
    obs, info = env.reset(seed=seed)
    for _ in range(max_steps):
        obs, _, terminated, truncated, info = env.step(policy.act(obs, info))
        if terminated or truncated:
            break
    return info
