"""Env speed: simulated seconds per wall second of Grid Search trials, as a ratio to raw ``mj_step`` of
Gymnasium's ``humanoid.xml`` measured in the same process (the anchor: it makes numbers from different
machines and loads comparable).

Per workload (task, operation), Grid Search trials run as the leaderboard runs them (through
``HideGroundTruth``). Before every control step the MuJoCo state is recorded; afterwards the same states are
replayed with raw ``mj_step`` (``frame_skip`` substeps each, welds and their poses restored), so the
``env / raw`` column compares the env with MuJoCo alone on the very same workload.

Run: ``python benchmarks/env_speed.py [--trials 3] [--write docs/benchmarks.md]``; with ``--robots floating
panda`` the same workloads per embodiment instead (the robot-speed section).
"""

from __future__ import annotations

import argparse
import os
import platform
import time
from pathlib import Path

import gymnasium
import mujoco
import numpy as np
from docsection import write_section

from connector_envs.benchmark.seeds import env_seed
from connector_envs.env import AssemblyEnv
from connector_envs.strategies import GridSearch, HideGroundTruth

#: The slowest contact-rich operation of each task (chair op 2: a backrest onto two dowels, the
#: face-to-face seat; shoe shelf op 1: a screw; plane op 9: a mortise-tenon wing; LEGO op 3: an arm).
WORKLOADS = (("chair", 2), ("shoe_shelf", 1), ("plane", 9), ("lego_figure", 3))
STATE = mujoco.mjtState.mjSTATE_INTEGRATION | mujoco.mjtState.mjSTATE_EQ_ACTIVE


def anchor_speed(steps: int = 4000) -> float:
    """Simulated seconds per wall second of raw ``mj_step`` on Gymnasium's humanoid (zero controls: it
    falls and lies on the floor, a contact-rich body of 27 dofs)."""
    path = Path(gymnasium.__file__).parent / "envs" / "mujoco" / "assets" / "humanoid.xml"
    model = mujoco.MjModel.from_xml_path(str(path))
    data = mujoco.MjData(model)
    mujoco.mj_step(model, data, nstep=100)  # warm up
    t0 = time.perf_counter()
    mujoco.mj_step(model, data, nstep=steps)
    return steps * model.opt.timestep / (time.perf_counter() - t0)


def workload_speed(
    task: str,
    operation: int,
    trials: int,
    fixture: str = "static",
    multiccd: bool | None = None,
    robot: str = "floating",
) -> dict[str, float]:
    """Grid Search trials on one operation: sim s per wall s of ``env.step`` and of raw ``mj_step`` on the
    same recorded states, the mean contact count, the successes and a reset's mean wall time (ms).
    ``fixture`` is the env's; ``multiccd`` overrides the env's choice of contact points per pair (None: the
    env's); ``robot`` the embodiment."""
    kwargs = {"fixture": fixture} if fixture != "static" else {}
    if robot != "floating":  # (older checkouts, run by speed_history.py, have no robot argument)
        kwargs["robot"] = robot
    env = AssemblyEnv(task, operation=operation, **kwargs)
    wrapped = HideGroundTruth(env)
    model, data = env.model, env.data
    states, eq_data, contacts = [], [], []
    wall, steps, successes, resets = 0.0, 0, 0, 0.0
    for seed in range(trials):  # tuning seeds: nothing here is a leaderboard result
        strategy = GridSearch(seed=seed)
        t0 = time.perf_counter()
        obs, info = wrapped.reset(seed=env_seed(task, operation, seed))
        resets += time.perf_counter() - t0
        if multiccd is not None:  # (imported here: older checkouts, run by speed_history.py, lack it)
            from connector_envs.model import set_multiple_contact_points

            set_multiple_contact_points(model.opt, multiccd)
        strategy.reset(obs, info)
        done = False
        while not done:
            action = strategy.act(obs, info)
            state = np.empty(mujoco.mj_stateSize(model, STATE))
            mujoco.mj_getState(model, data, state, STATE)
            states.append((state, data.ctrl.copy()))
            eq_data.append(model.eq_data.copy())
            t0 = time.perf_counter()
            obs, _, terminated, truncated, info = wrapped.step(action)
            wall += time.perf_counter() - t0
            contacts.append(data.ncon)
            steps += 1
            done = terminated or truncated
        successes += env.outcome().success
    raw = 0.0
    replay = mujoco.MjData(model)
    for (state, ctrl), weld_poses in zip(states, eq_data, strict=True):
        model.eq_data[:] = weld_poses
        mujoco.mj_setState(model, replay, state, STATE)
        replay.ctrl[:] = ctrl
        t0 = time.perf_counter()
        mujoco.mj_step(model, replay, nstep=env.frame_skip)
        raw += time.perf_counter() - t0
    simulated = steps * env.frame_skip * model.opt.timestep
    return {
        "env": simulated / wall,
        "raw": simulated / raw,
        "contacts": float(np.mean(contacts)),
        "steps": steps,
        "successes": successes,
        "trials": trials,
        "reset_ms": 1000 * resets / trials,
    }


def machine() -> str:
    return f"{platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}, MuJoCo {mujoco.__version__}"


def report(trials: int, fixture: str = "static", multiccd: bool | None = None) -> str:
    anchor = anchor_speed()
    lines = [
        f"Anchor: raw `mj_step` of Gymnasium's `humanoid.xml`, {anchor:.1f} simulated s per wall s "
        f"({machine()}). Grid Search, {trials} trials per operation on seeds 0-{trials - 1}.",
        "",
        "| task | op | sim s / wall s | ratio to anchor | raw mj_step, same states | env / raw | contacts "
        "(mean) | steps | successes | reset (ms) |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for task, op in WORKLOADS:
        r = workload_speed(task, op, trials, fixture, multiccd)
        anchor_after = anchor_speed()  # the machine may change pace: average the anchor around the run
        ratio = r["env"] / ((anchor + anchor_after) / 2)
        lines.append(
            f"| {task} | {op} | {r['env']:.1f} | {ratio:.2f} | {r['raw']:.1f} | {r['env'] / r['raw']:.2f} "
            f"| {r['contacts']:.0f} | {r['steps']} | {r['successes']}/{r['trials']} | {r['reset_ms']:.1f} |"
        )
        anchor = anchor_after
    return "\n".join(lines)


def robot_report(trials: int, robots: list[str]) -> str:
    """The same workloads per embodiment, each against the first robot's speed on it (measured in turn,
    per workload, so a change of pace tilts no robot)."""
    lines = [
        f"Grid Search, {trials} trials per operation on seeds 0-{trials - 1} ({machine()}); the ratio is each "
        f"embodiment's sim s per wall s over {robots[0]}'s on the same operation.",
        "",
        "| task | op | "
        + " | ".join(f"{r}: sim s / wall s" for r in robots)
        + " | "
        + " | ".join(f"{r} / {robots[0]}" for r in robots[1:])
        + " |",
        "|---|---|" + "---|" * (2 * len(robots) - 1),
    ]
    for task, op in WORKLOADS:
        speed = [workload_speed(task, op, trials, robot=r)["env"] for r in robots]
        ratios = " | ".join(f"{s / speed[0]:.2f}" for s in speed[1:])
        lines.append(f"| {task} | {op} | " + " | ".join(f"{s:.1f}" for s in speed) + f" | {ratios} |")
    return "\n".join(lines)


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=3)
    parser.add_argument("--write", type=Path, help="also write the table into this file's env-speed section")
    parser.add_argument("--fixture", default="static", choices=("static", "weld"), help="the env's fixture")
    parser.add_argument(
        "--multiccd", choices=("on", "off"), help="force MuJoCo's multiccd (default: the env's choice)"
    )
    parser.add_argument(
        "--robots",
        nargs="+",
        help="compare embodiments instead (e.g. floating panda; the panda needs the arm extra); --write "
        "then fills the robot-speed section",
    )
    args = parser.parse_args()
    if args.robots:
        table = robot_report(args.trials, args.robots)
        section = "robot-speed"
    else:
        table = report(args.trials, args.fixture, None if args.multiccd is None else args.multiccd == "on")
        section = "env-speed"
    print(table)
    if args.write:
        write_section(args.write, section, table)
