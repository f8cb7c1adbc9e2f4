"""Simulator faults: states no real assembly reaches, detected after every control step so that a blow-up
truncates the episode (``info["sim_unstable"]``, with the reason in ``info["sim_fault"]``) and is counted
apart by the leaderboard, never as a strategy's success or failure.

Bounds, against what normal episodes reach: in search (grid and hybrid on every operation) bodies move
at most ~0.09 m/s (the gripper's 2 mm per 50 ms step) and contacts penetrate at most ~0.08 mm (the stiff
contact parameters); random full-speed yaw swings a 1.5 kg shelf panel's origin at up to 1.4 m/s. A 1 g
dowel ejected at 8 m/s, or a part 1 mm deep inside another, is a fault.
"""

from __future__ import annotations

import mujoco
import numpy as np

from .model import SceneIndex

#: A free body faster than this (m/s) has been ejected.
MAX_BODY_SPEED = 5.0
#: A contact deeper than this (m) means the solver lost it.
MAX_PENETRATION = 1.0e-3


def detect_fault(model: mujoco.MjModel, data: mujoco.MjData, index: SceneIndex, warnings_before: int) -> str:
    """Why the state is not physical, or ``""`` when it is."""
    if int(data.warning.number.sum()) > warnings_before:
        kinds = [mujoco.mjtWarning(i).name for i in np.nonzero(data.warning.number)[0]]
        return f"MuJoCo warning {', '.join(kinds)}"
    if not (np.isfinite(data.qpos).all() and np.isfinite(data.qvel).all()):
        return "non-finite state"
    speeds = np.linalg.norm(data.qvel[index.free_dofs], axis=1)
    if speeds.size and float(speeds.max()) > MAX_BODY_SPEED:
        i = int(np.argmax(speeds))
        return f"body {index.free_bodies[i]} moves at {speeds[i]:.2f} m/s (bound {MAX_BODY_SPEED:g})"
    if data.ncon:
        depth = -data.contact.dist[: data.ncon]
        k = int(np.argmax(depth))
        if depth[k] > MAX_PENETRATION:
            c = data.contact[k]
            b1, b2 = model.geom_bodyid[c.geom1], model.geom_bodyid[c.geom2]
            return (
                f"contact {model.body(b1).name} / {model.body(b2).name} {depth[k] * 1e3:.2f} mm deep "
                f"(bound {MAX_PENETRATION * 1e3:g} mm)"
            )
    return ""
