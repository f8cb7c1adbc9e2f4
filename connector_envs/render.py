"""Offscreen pictures of tasks: assembled and exploded renders with attachment points marked.

Headless rendering needs ``MUJOCO_GL=egl`` (or ``osmesa``) set before MuJoCo creates a context; the
functions here set ``egl`` when nothing is set.
"""

from __future__ import annotations

import os
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")  # effective only if MuJoCo was not imported before

import mujoco
import numpy as np

from .geometry import Pose
from .protocol import Protocol
from .scene import assembled_poses, assembled_scene
from .task import Task


def _camera(
    center: np.ndarray, extent: float, azimuth: float = 135.0, elevation: float = -25.0
) -> mujoco.MjvCamera:
    cam = mujoco.MjvCamera()
    cam.type = mujoco.mjtCamera.mjCAMERA_FREE
    cam.lookat[:] = center
    cam.distance = 1.9 * extent
    cam.azimuth = azimuth
    cam.elevation = elevation
    return cam


def render_scene(
    spec: mujoco.MjSpec,
    width: int = 960,
    height: int = 720,
    show_sites: bool = False,
    azimuth: float = 135.0,
    elevation: float = -25.0,
    lookat: np.ndarray | None = None,
    distance: float | None = None,
) -> np.ndarray:
    """Render a spec from a camera framing all its bodies (or at ``lookat`` / ``distance``); returns an
    (h, w, 3) uint8 image."""
    spec.visual.global_.offwidth = max(width, 640)
    spec.visual.global_.offheight = max(height, 480)
    spec.visual.quality.shadowsize = 0
    model = spec.compile()
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    pts = data.xpos[1:]
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    extent = float(max(np.linalg.norm(hi - lo), 0.02))
    model.site_size[:, 0] = 0.008 * extent  # attachment markers scale with the product
    opt = mujoco.MjvOption()
    opt.sitegroup[4] = 1 if show_sites else 0
    with mujoco.Renderer(model, height, width) as renderer:
        cam = _camera((lo + hi) / 2 if lookat is None else np.asarray(lookat), extent, azimuth, elevation)
        if distance is not None:
            cam.distance = distance
        renderer.update_scene(data, camera=cam, scene_option=opt)
        return renderer.render().copy()


def exploded_poses(task: Task, factor: float = 0.8) -> tuple[dict[str, Pose], dict[str, Pose]]:
    """Parts pushed away from the product's centre; connectors ride with the part they enter first and
    stand out of it along their axis."""
    parts, connectors = assembled_poses(task)
    center = np.mean([p.t for p in parts.values()], axis=0)
    offset = {pid: (p.t - center) * factor for pid, p in parts.items()}
    # keep everything above the floor: the lowest part stays at its assembled height
    lift = min(p.t[2] for p in parts.values()) - min(p.t[2] + offset[pid][2] for pid, p in parts.items())
    offset = {pid: o + np.array([0.0, 0.0, lift]) for pid, o in offset.items()}
    out_parts = {pid: Pose(p.R, p.t + offset[pid]) for pid, p in parts.items()}
    out_conn = {}
    for iid, pose in connectors.items():
        inst = task.graph.instance_by_id[iid]
        spec = task.graph.connector_of(inst.id)
        shift = offset[inst.attachment_1.part] + pose.R[:, 2] * spec.length * 0.8
        out_conn[iid] = Pose(pose.R, pose.t + shift)
    return out_parts, out_conn


def render_task_pictures(task: Task, out: Path, width: int = 960, height: int = 720) -> list[Path]:
    """Write ``assembled.png``, ``exploded.png`` (attachment points marked) and ``graph.png``."""
    import matplotlib.pyplot as plt

    from .plotting import draw_graph

    out.mkdir(parents=True, exist_ok=True)
    parts, connectors = assembled_poses(task)
    written = []
    img = render_scene(assembled_scene(task, parts, connectors), width, height)
    plt.imsave(out / "assembled.png", img)
    written.append(out / "assembled.png")
    ep, ec = exploded_poses(task)
    img = render_scene(assembled_scene(task, ep, ec), width, height, show_sites=True)
    plt.imsave(out / "exploded.png", img)
    written.append(out / "exploded.png")
    draw_graph(task.graph, out / "graph.png", title=None)
    written.append(out / "graph.png")
    return written


def record_episode(
    task: str,
    operation: int,
    strategy: str,
    seed: int,
    path: Path,
    every: int = 1,
    width: int = 480,
    height: int = 360,
    protocol: Protocol | None = None,
    camera: str = "scene",
    force_trace: bool = True,
) -> tuple[Path, bool]:
    """A GIF of the protocol's trial ``seed`` of ``strategy`` (any name the leaderboard takes) on one
    operation, from its first step to its last: the same reset and strategy seeds as its trial record, run
    through ``HideGroundTruth``; every ``every``-th control step is a frame, played at the control rate
    (under ``protocol``, the paper's by default), the last one held for a second. ``camera``: a camera of
    the model (``"scene"``, close to the operation; ``"gripper/wrist"``; ``"track"``, the far view).
    ``force_trace`` draws the wrist's true force beside the picture (lateral and axial, N, up to the
    frame's step). Returns the path and whether the episode succeeded."""
    from PIL import Image

    from .benchmark.seeds import env_seed
    from .env import AssemblyEnv
    from .strategies import Episode, HideGroundTruth
    from .strategies.isolated import make_strategy

    env = AssemblyEnv(
        task,
        operation=operation,
        protocol=protocol,
        render_mode="rgb_array",
        width=width,
        height=height,
        camera_name=camera,
    )
    episode = Episode(
        HideGroundTruth(env), make_strategy(strategy, seed), seed=env_seed(task, operation, seed)
    )
    forces = [env.gripper.wrench(env.data)[:3]]
    shots = [(env.render(), 0)]
    for step in episode:
        forces.append(env.gripper.wrench(env.data)[:3])
        if episode.steps % every == 0 or step.done:
            shots.append((env.render(), episode.steps))
    success = env.outcome().success
    env.close()
    trace = np.array(forces)
    frames = [
        np.concatenate([image, force_panel(trace, k, height)], axis=1) if force_trace else image
        for image, k in shots
    ]
    images = [Image.fromarray(f) for f in frames]
    path.parent.mkdir(parents=True, exist_ok=True)
    duration = round(1000 * every / env.metadata["render_fps"])
    durations = [duration] * (len(images) - 1) + [max(1000, duration)]
    images[0].save(path, save_all=True, append_images=images[1:], duration=durations, loop=0)
    return path, success


def force_panel(forces: np.ndarray, upto: int, height: int) -> np.ndarray:
    """An (height, ~0.8 height, 3) picture of the wrist force over the episode's steps: the lateral
    magnitude and the axial (z) component, drawn up to step ``upto``, on axes fixed for the whole episode
    (so a frame sequence does not rescale)."""
    from PIL import Image, ImageDraw

    w, h = int(0.8 * height), height
    panel = Image.new("RGB", (w, h), (250, 250, 250))
    draw = ImageDraw.Draw(panel)
    forces = np.nan_to_num(forces, nan=0.0, posinf=0.0, neginf=0.0)  # a faulted step's reading
    lateral, axial = np.linalg.norm(forces[:, :2], axis=1), forces[:, 2]
    top = max(float(np.abs(axial).max()), float(lateral.max()), 1.0)
    left, right, y0, y1 = 8, w - 8, 24, h - 20
    zero = (y0 + y1) / 2  # the axial force may push (+) or pull (-)

    def y(value: float) -> float:
        return zero - value / top * (y1 - y0) / 2

    n = max(len(forces) - 1, 1)
    draw.line([(left, zero), (right, zero)], fill=(190, 190, 190))
    for values, colour in ((lateral, (31, 119, 180)), (axial, (214, 39, 40))):
        pts = [(left + (right - left) * i / n, y(v)) for i, v in enumerate(values[: upto + 1])]
        if len(pts) > 1:
            draw.line(pts, fill=colour, width=2)
    draw.text((left, 4), f"wrist force, +-{top:.0f} N", fill=(0, 0, 0))
    draw.text((left, h - 16), "lateral", fill=(31, 119, 180))
    draw.text((left + 56, h - 16), "axial", fill=(214, 39, 40))
    draw.text((right - 64, h - 16), f"step {upto}", fill=(0, 0, 0))
    return np.asarray(panel)
