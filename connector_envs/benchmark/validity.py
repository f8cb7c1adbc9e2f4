"""Validity checks of the simulation, as functions that tests and benchmarks share: does a fastened
connection hold under load, does a grasp hold, does the oracle solve an operation.

Loads are scaled to the task (furniture 20 N and 1 N m, the plane 5 N and 0.05 N m, the LEGO figure 2 N
and 5 mN m), applied for ``seconds`` along and about each axis in turn, in both directions.
"""

from __future__ import annotations

from typing import NamedTuple

import mujoco
import numpy as np

from ..env import AssemblyEnv
from ..strategies import Oracle, run_episode
from ..task import load_task
from ..welds import body_pose, release, set_weld

#: (force N, torque N m) per task; the default for other tasks is the furniture's.
TASK_LOADS = {"plane": (5.0, 0.05), "lego_figure": (2.0, 0.005)}
FURNITURE_LOAD = (20.0, 1.0)


class Drift(NamedTuple):
    """Worst displacement (m) and rotation (rad) of a body relative to another under the loads."""

    translation: float
    rotation: float
    stable: bool  # no simulator warning and finite state throughout


def loads_for(task: str) -> tuple[float, float]:
    return TASK_LOADS.get(task, FURNITURE_LOAD)


def hold_under_loads(
    env: AssemblyEnv,
    body: str,
    relative_to: str,
    force: float,
    torque: float,
    seconds: float = 2.0,
    at_site: int | None = None,
) -> Drift:
    """Apply ``force`` along and ``torque`` about each world axis, both signs, ``seconds`` each, to
    ``body`` (the force at site ``at_site``, e.g. the held attachment, else at the centre of mass); the
    worst drift of its pose relative to ``relative_to`` (a body name or ``"flange"``), measured from the
    pose it had before the first load."""
    m, d, idx = env.model, env.data, env.index
    b = idx.bodies[body]

    def partner_pose():
        return (
            env.gripper.flange_pose(d) if relative_to == "flange" else body_pose(d, idx.bodies[relative_to])
        )

    mujoco.mj_forward(m, d)
    rel0 = partner_pose().inverse().compose(body_pose(d, b))
    worst_t = worst_r = 0.0
    stable = True
    warnings0 = int(d.warning.number.sum())
    steps = max(1, round(seconds / m.opt.timestep))
    for axis in range(6):
        for sign in (1.0, -1.0):
            wrench = np.zeros(6)
            wrench[axis] = sign * (force if axis < 3 else torque)
            for _ in range(steps):
                lever = (d.site_xpos[at_site] - d.xipos[b]) if at_site is not None else np.zeros(3)
                d.xfrc_applied[b, :3] = wrench[:3]
                d.xfrc_applied[b, 3:] = wrench[3:] + np.cross(lever, wrench[:3])
                mujoco.mj_step(m, d)
            mujoco.mj_kinematics(m, d)
            if not np.all(np.isfinite(d.qpos)) or int(d.warning.number.sum()) > warnings0:
                stable = False
                break
            rel = partner_pose().inverse().compose(body_pose(d, b))
            worst_t = max(worst_t, float(np.linalg.norm(rel.t - rel0.t)))
            c = (np.trace(rel.R @ rel0.R.T) - 1.0) / 2.0
            worst_r = max(worst_r, float(np.arccos(np.clip(c, -1.0, 1.0))))
        if not stable:
            break
    d.xfrc_applied[b] = 0.0
    return Drift(worst_t, worst_r, stable)


def connection_drift(
    task: str, operation: int, seed: int = 0, seconds: float = 2.0, robot: str = "floating"
) -> tuple[bool, Drift]:
    """Fasten operation ``operation`` with the oracle (held by ``robot``), release the grasp (the fixed
    component stays on its fixture), load the held component and measure its drift relative to the fixed
    reference body. Returns (fastened, drift)."""
    env = AssemblyEnv(task, operation=operation, robot=robot)
    run_episode(env, Oracle(), seed=seed)
    truth = env.ground_truth()
    fastened = env.outcome().fastened
    env.data.eq_active[env.index.grasp[truth.held_body]] = 0
    force, torque = loads_for(task)
    site = env.index.sites[str(env.current_operation.pairs[0][1])]
    return fastened, hold_under_loads(
        env, truth.held_body, truth.reference_body, force, torque, seconds, site
    )


def grasp_drift(
    task: str, operation: int, seed: int = 0, seconds: float = 2.0, robot: str = "floating"
) -> Drift:
    """Load the held component of an operation right after reset, in the gripper (or ``robot``'s hand)
    with its contacts off (the gripper may give way; only the grasp is measured), at its held attachment
    (where the gripper holds it and contacts push), and measure its drift relative to the flange."""
    env = AssemblyEnv(task, operation=operation, robot=robot)
    env.reset(seed=seed)
    truth = env.ground_truth()
    geoms = env.index.geoms[truth.held_body]
    env.model.geom_contype[geoms] = env.model.geom_conaffinity[geoms] = 0
    force, torque = loads_for(task)
    site = env.index.sites[str(env.current_operation.pairs[0][1])]
    return hold_under_loads(env, truth.held_body, "flange", force, torque, seconds, site)


def never_held_parts(task: str) -> list[str]:
    """Parts no operation of ``task`` holds (they are only ever fixed: the base of each assembly)."""
    graph = load_task(task).graph
    held = {b for op in graph.operations() for b in op.held}
    return sorted(set(graph.part_by_id) - held)


def part_grasp_drift(task: str, part: str, seed: int = 0, seconds: float = 2.0) -> Drift:
    """The grasp of a part no operation holds (:func:`never_held_parts`): in the first operation that
    fixes it, taken off its fixture into the gripper where it stands, its contacts off, loaded at its
    centre of mass; its drift relative to the flange."""
    k = next(op.index for op in load_task(task).graph.operations() if part in op.fixed)
    env = AssemblyEnv(task, operation=k, fixture="weld")
    env.reset(seed=seed)
    op = env.current_operation
    idx, m, d = env.index, env.model, env.data
    # the gripper lets go of the held part; the part leaves its fixture alone (its component stays behind)
    release(d, [idx.grasp[env.ground_truth().held_body], *(idx.fixture[b] for b in op.fixed)])
    release(d, list(idx.pair_weld.values()))
    mujoco.mj_kinematics(m, d)
    set_weld(m, d, idx.grasp[part])  # the gripper holds it where it stands
    for b in (*op.fixed, *op.held):
        m.geom_contype[idx.geoms[b]] = m.geom_conaffinity[idx.geoms[b]] = 0
    force, torque = loads_for(task)
    return hold_under_loads(env, part, "flange", force, torque, seconds)
