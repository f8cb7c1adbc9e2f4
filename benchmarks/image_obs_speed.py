"""What image observations cost: control steps per wall second under each ``obs_mode`` and image size, as
a ratio to the ``"state"`` env on the same operation and the same actions, measured in the same run (the
anchor; machines and loads differ, ratios travel).

Each row steps one single-operation env with a fixed sequence of actions (down and sideways, in contact
after ~10 steps) for ``--steps`` steps; each mode runs ``--repeats`` times, alternated with the others, and
keeps its fastest run (noise only adds time). Rendering is MuJoCo's offscreen OpenGL (``MUJOCO_GL``: EGL
here, on the CPU where the machine has no GPU).

Run: ``MUJOCO_GL=egl python benchmarks/image_obs_speed.py [--steps 60] [--write docs/benchmarks.md]``.
"""

from __future__ import annotations

import argparse
import os
import platform
import time
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np
from docsection import write_section

from connector_envs.env import AssemblyEnv

#: (task, operation): a light scene (LEGO's first arm) and a heavy one (the chair's backrest on two dowels).
WORKLOADS = (("lego_figure", 0), ("chair", 2))
#: (obs_mode, cameras, side): the anchor first.
MODES = (
    ("state", ("wrist", "scene"), 64),
    ("rgb", ("wrist",), 64),
    ("rgb", ("wrist", "scene"), 64),
    ("rgbd", ("wrist", "scene"), 64),
    ("state+rgbd", ("wrist", "scene"), 64),
    ("rgb", ("wrist", "scene"), 128),
)


def actions(steps: int) -> np.ndarray:
    rng = np.random.default_rng(0)
    a = np.zeros((steps, 6), dtype=np.float32)
    a[:, 2] = -0.6
    a[:, :2] = rng.uniform(-0.3, 0.3, (steps, 2))
    return a


def step_time(task: str, operation: int, mode: tuple[str, tuple[str, ...], int], steps: int) -> float:
    """Wall seconds of ``steps`` control steps (the first image made before the clock starts)."""
    obs_mode, cameras, side = mode
    env = AssemblyEnv(
        task, operation=operation, obs_mode=obs_mode, cameras=cameras, image_width=side, image_height=side
    )
    env.reset(seed=0)  # a tuning seed
    t0 = time.perf_counter()
    for a in actions(steps):
        *_, terminated, truncated, _ = env.step(a)
        if terminated or truncated:  # (the same steps in every mode: the images change nothing)
            env.reset(seed=0)
    elapsed = time.perf_counter() - t0
    env.close()
    return elapsed


def label(mode: tuple[str, tuple[str, ...], int]) -> str:
    obs_mode, cameras, side = mode
    return obs_mode if obs_mode == "state" else f"{obs_mode}, {'+'.join(cameras)}, {side}x{side}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=60)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--write", type=Path, help="also write the table into this file's section")
    args = parser.parse_args()
    lines = [
        f"`python benchmarks/image_obs_speed.py --steps {args.steps}` on {platform.processor() or platform.machine()}"
        f", {os.cpu_count()} cores, MUJOCO_GL={os.environ['MUJOCO_GL']}: steps per second, and the time of a "
        "step as a multiple of the state env's on the same operation and actions (fastest of "
        f"{args.repeats} alternated runs).",
        "",
        "| task op | obs_mode | steps/s | x state |",
        "|---|---|---:|---:|",
    ]
    for task, op in WORKLOADS:
        best = [float("inf")] * len(MODES)
        for _ in range(args.repeats):
            for i, mode in enumerate(MODES):
                best[i] = min(best[i], step_time(task, op, mode, args.steps))
        for mode, t in zip(MODES, best, strict=True):
            lines.append(f"| {task} {op} | {label(mode)} | {args.steps / t:.0f} | {t / best[0]:.1f} |")
    text = "\n".join(lines)
    print(text)
    if args.write:
        write_section(args.write, "image-observations", text)


if __name__ == "__main__":
    main()
