"""The pictures of the README and docs/env.md, made from the env as it is (run again after a change to
geometry, cameras or rendering):

* ``docs/pictures/hero.png``: the chair mid-assembly (the oracle has fastened the first operations of
  the full task; the gripper holds the next part above its place);
* ``docs/pictures/insertion.gif``: one insertion from the operation's close camera with the wrist force
  beside it (Spiral Search on the chair's op 5, tuning seed 0);
* ``docs/pictures/cameras.png``: what ``obs_mode`` observes at the start of one operation per task: the
  wrist camera's RGB and depth, the scene camera's RGB;
* ``docs/pictures/gripper.png``: the floating gripper holding a dowel above its hole;
* ``docs/pictures/arm.png``: the Franka Panda (``robot="panda"``, the arm extra) at the chair's op 5.

    MUJOCO_GL=egl python benchmarks/env_pictures.py [--out docs/pictures]
"""

from __future__ import annotations

import argparse
import os

os.environ.setdefault("MUJOCO_GL", "egl")

from pathlib import Path

import mujoco
import numpy as np
from PIL import Image, ImageDraw

from connector_envs.env import AssemblyEnv
from connector_envs.render import record_episode
from connector_envs.strategies.reference import Oracle

ROOT = Path(__file__).resolve().parent.parent
#: (task, operation) shown by the cameras picture: a dowel, a screw, a mortise-tenon wing, a LEGO arm.
CAMERA_OPS = (("chair", 5), ("shoe_shelf", 1), ("plane", 9), ("lego_figure", 3))
#: The chair operation the hero picture stops before (the backrest's rail onto its dowels).
HERO_OPERATION = 12


def hero(path: Path, width: int = 960, height: int = 540) -> None:
    env = AssemblyEnv("chair")
    env.model.vis.global_.offwidth, env.model.vis.global_.offheight = width, height
    obs, info = env.reset(seed=0)
    oracle = Oracle()
    oracle.reset(obs, info)
    while info["operation"] < HERO_OPERATION:
        obs, _, terminated, truncated, info = env.step(oracle.act(obs, info))
        assert not (terminated or truncated), "the oracle failed an operation of the chair"
    for _ in range(8):  # a little lower, the held part over its place
        obs, *_ = env.step(np.array([0, 0, -0.4, 0, 0, 0], dtype=np.float32))
    fixed = [env.index.bodies[b] for b in env.current_operation.fixed]
    centre = env.data.xpos[fixed].mean(axis=0)
    cam = mujoco.MjvCamera()
    cam.type = mujoco.mjtCamera.mjCAMERA_FREE
    cam.lookat[:], cam.distance, cam.azimuth, cam.elevation = centre, 1.3, 120.0, -22.0
    renderer = mujoco.Renderer(env.model, height, width)
    renderer.update_scene(env.data, camera=cam)
    Image.fromarray(renderer.render()).save(path)
    renderer.close()
    env.close()


def labelled(image: np.ndarray, text: str) -> np.ndarray:
    picture = Image.fromarray(image)
    draw = ImageDraw.Draw(picture)
    draw.rectangle([0, 0, 8 + 6 * len(text), 14], fill=(255, 255, 255))
    draw.text((3, 2), text, fill=(0, 0, 0))
    return np.asarray(picture)


def cameras(path: Path, side: int = 160) -> None:
    rows = []
    for task, op in CAMERA_OPS:
        env = AssemblyEnv(task, operation=op, obs_mode="rgbd", image_width=side, image_height=side)
        obs, _ = env.reset(seed=0)
        depth = obs["wrist_depth"][..., 0]
        near, far = float(depth.min()), float(np.percentile(depth, 90))
        grey = (255 * np.clip((depth - near) / max(far - near, 1e-6), 0, 1)).astype(np.uint8)
        rows.append(
            np.concatenate(
                [
                    labelled(obs["wrist_rgb"], f"{task} op {op}: wrist"),
                    labelled(np.repeat(grey[..., None], 3, axis=2), "wrist depth"),
                    labelled(obs["scene_rgb"], "scene"),
                ],
                axis=1,
            )
        )
        env.close()
    Image.fromarray(np.concatenate(rows, axis=0)).save(path)


def gripper(path: Path) -> None:
    env = AssemblyEnv(
        "plane", operation=1, render_mode="rgb_array", width=480, height=360, camera_name="scene"
    )
    env.reset(seed=0)
    Image.fromarray(env.render()).save(path)
    env.close()


def arm(path: Path, width: int = 960, height: int = 720) -> bool:
    """The Panda at the chair's op 5 (a front rail onto two dowels); False where the arm extra is missing."""
    from connector_envs.arm import MissingArmModel

    try:
        env = AssemblyEnv("chair", operation=5, robot="panda")
    except MissingArmModel:
        return False
    env.reset(seed=0)
    env.model.vis.global_.offwidth, env.model.vis.global_.offheight = width, height
    cam = mujoco.MjvCamera()
    cam.type = mujoco.mjtCamera.mjCAMERA_FREE
    base = env.data.xpos[env.model.body("panda/panda0_link0").id]
    cam.lookat[:] = (base + env.gripper.flange_pose(env.data).t) / 2 + np.array([0.0, 0.0, 0.1])
    cam.distance, cam.azimuth, cam.elevation = 1.9, 150.0, -15.0
    renderer = mujoco.Renderer(env.model, height, width)
    renderer.update_scene(env.data, camera=cam)
    Image.fromarray(renderer.render()).save(path)
    renderer.close()
    env.close()
    return True


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=ROOT / "docs" / "pictures")
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    hero(args.out / "hero.png")
    cameras(args.out / "cameras.png")
    gripper(args.out / "gripper.png")
    _, success = record_episode(
        "chair", 5, "spiral", 0, args.out / "insertion.gif", every=2, width=320, height=240
    )
    names = ["hero.png", "cameras.png", "gripper.png", "insertion.gif"]
    if arm(args.out / "arm.png"):
        names.append("arm.png")
    for name in names:
        size = (args.out / name).stat().st_size // 1024
        print(f"wrote {(args.out / name)} ({size} KiB)" + (f": {success=}" if name.endswith("gif") else ""))


if __name__ == "__main__":
    main()
