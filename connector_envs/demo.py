"""The end-to-end example ``make run`` runs until the leaderboard lands: every task's graph, its
operations, pose alignment under annotation noise, and pictures."""

from __future__ import annotations

from collections import Counter
from pathlib import Path

import numpy as np

from .alignment import noisy_alignment_metrics
from .task import TASKS, Task, load_task

#: Points sampled per part for the Chamfer distance.
CLOUD_POINTS = 1000


def part_clouds(task: Task, n: int = CLOUD_POINTS, seed: int = 0) -> dict[str, np.ndarray]:
    """Surface point clouds of the parts (their own frames), sampled from the visual meshes."""
    import trimesh

    out = {}
    for pid, part in task.parts.items():
        mesh = trimesh.load(str(part.visual), force="mesh")
        points, _ = trimesh.sample.sample_surface(mesh, n, seed=seed)
        out[pid] = np.asarray(points)
    return out


def run_demo(out: Path, noise_mm: float = 1.0, trials: int = 10) -> None:
    from tqdm import tqdm

    from .plotting import draw_graph

    out.mkdir(parents=True, exist_ok=True)
    rows = []
    for name in tqdm(TASKS, desc="tasks"):
        task = load_task(name)
        ops = task.graph.operations()
        types = Counter(o.type for o in ops)
        m = noisy_alignment_metrics(task.graph, noise_mm * 1e-3, part_clouds(task), trials=trials)
        draw_graph(task.graph, out / f"{name}_graph.png")
        rows.append((task.title, len(task.graph.parts), len(ops), types, m))
    print()
    print(
        f"{'task':<14}{'parts':>6}{'steps':>6}  {'MT':>3}{'dowel':>6}{'screw':>6}   "
        f"pose alignment at {noise_mm:g} mm attachment noise: GD (rad)  RMSE (mm)  CD (mm)  PA"
    )
    for title, parts, steps, types, m in rows:
        print(
            f"{title:<14}{parts:>6}{steps:>6}  {types['mortise_tenon']:>3}{types['dowel']:>6}{types['screw']:>6}   "
            f"{'':>38}{m.gd:>8.4f}{m.rmse * 1000:>11.3f}{m.cd * 1000:>9.3f}{m.pa:>5.2f}"
        )
    try:
        from .render import render_task_pictures

        for name in TASKS:
            render_task_pictures(load_task(name), out / name)
        print(f"\nwrote graph drawings and renders to {out}/")
    except Exception as exc:  # rendering needs an OpenGL backend (MUJOCO_GL=egl); the rest does not
        print(f"\nwrote graph drawings to {out}/ (renders skipped: {exc})")
