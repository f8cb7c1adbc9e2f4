"""Reference strategies that check the benchmark measures search (the honest-benchmark rules).

* :class:`Oracle` reads the ground truth in ``info`` (the true error of the held attachment and of the
  held component's orientation): it knows the hidden offset, so it must succeed nearly always. It is
  ``privileged``: it needs the env's full info and is never ranked.
* :class:`BelievedTarget` sees only the observation and pushes straight down at the believed target,
  laterally compliant (it never backs off): it must fail whenever the hidden offset exceeds what the
  chamfers capture, and succeed when there is no offset.

Both turn screws the same way once engaged: clockwise seen from above (negative yaw), descending at the
thread's pitch plus a light push.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from ..contract import ACTION_SIZE, MAX_TILT, MAX_TRANSLATION, MAX_YAW, OBS, screw_engaged
from .base import DEFAULT_SCREW_PITCH, screw_pitch, screw_turn

#: Hover height above the target before the final descent (m), and alignment needed to descend (m).
HOVER = 0.003
ALIGNED = 0.08e-3
GAIN = 0.5


def _approach(error: np.ndarray) -> np.ndarray:
    """Centre over the target, hover, then descend once aligned (or once already in)."""
    a = np.zeros(ACTION_SIZE)
    a[:2] = np.clip(-GAIN * error[:2] / MAX_TRANSLATION, -1, 1)
    aligned = np.linalg.norm(error[:2]) < ALIGNED
    if (error[2] < HOVER + 0.0005 and aligned) or error[2] < 0.0005:
        a[2] = -0.5
    else:
        a[2] = np.clip(-(error[2] - HOVER) / MAX_TRANSLATION, -1, 1)
    return a


class Oracle:
    """Knows the truth (from the env's full ``info``): the validity check that the task is solvable."""

    name = "oracle"
    privileged = True

    def __init__(self, seed: int = 0):
        pass  # deterministic; ``seed`` keeps the strategies' constructor signature

    def reset(self, obs: np.ndarray, info: Mapping[str, Any]) -> None:
        if "held_attachment_error" not in info:
            raise ValueError("the oracle needs the env's full info (ground truth); it cannot run hidden")

    def act(self, obs: np.ndarray, info: Mapping[str, Any]) -> np.ndarray:
        if screw_engaged(obs):
            return screw_turn(float(info["screw_pitch"]))
        a = _approach(np.asarray(info["held_attachment_error"], dtype=float))
        a[3:6] = np.clip(
            GAIN * np.asarray(info["held_rotation_error"]) / np.array([MAX_TILT, MAX_TILT, MAX_YAW]), -1, 1
        )
        return a


#: The blind push: downward action (half speed) and lateral gain towards the believed target.
PUSH = 0.5


class BelievedTarget:
    """A compliant straight push at the believed target (observation only): centred over it, descending
    and pushing down without ever backing off, an engaged screw turned home. The validity check that the
    hidden offset really has to be searched for. The screw's pitch comes from the public info."""

    name = "blind"
    privileged = False

    def __init__(self, seed: int = 0):
        self.pitch = DEFAULT_SCREW_PITCH

    def reset(self, obs: np.ndarray, info: Mapping[str, Any]) -> None:
        self.pitch = screw_pitch(info)

    def act(self, obs: np.ndarray, info: Mapping[str, Any] | None = None) -> np.ndarray:
        if screw_engaged(obs):
            return screw_turn(self.pitch)
        a = np.zeros(ACTION_SIZE)
        a[:2] = np.clip(-GAIN * obs[OBS.believed_error][:2] / MAX_TRANSLATION, -1, 1)
        a[2] = -PUSH
        a[3:5] = np.clip(-GAIN * obs[OBS.tool_rotation][:2] / MAX_TILT, -1, 1)
        return a


REFERENCE_STRATEGIES = {s.name: s for s in (Oracle, BelievedTarget)}
