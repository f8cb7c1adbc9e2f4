"""Pose alignment: speed of the closed form against scipy.optimize on the same inputs, and a Table-3-style
table (GD / RMSE / CD / PA) of whole-graph alignment under attachment annotation noise.

Run: ``python benchmarks/alignment.py [--trials 20] [--repeats 2000]``.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from scipy.optimize import least_squares
from scipy.spatial.transform import Rotation

from connector_envs.alignment import align, noisy_alignment_metrics
from connector_envs.demo import part_clouds
from connector_envs.task import TASKS, load_task


def _problem(rng, k):
    R = Rotation.random(random_state=rng).as_matrix()
    xa = rng.uniform(-0.2, 0.2, (k, 3))
    na = rng.normal(size=(k, 3))
    na /= np.linalg.norm(na, axis=1, keepdims=True)
    xb = xa @ R.T + rng.uniform(-0.5, 0.5, 3) + rng.normal(scale=1e-3, size=(k, 3))
    nb = -(na @ R.T)
    return xa, na, xb, nb


def _scipy(xa, na, xb, nb, alpha=1.0):
    def residual(p):
        R = Rotation.from_rotvec(p[:3]).as_matrix()
        return np.concatenate([(xa @ R.T + p[3:] - xb).ravel(), np.sqrt(alpha) * (na @ R.T + nb).ravel()])

    return least_squares(residual, np.zeros(6)).x


def speed(repeats: int) -> None:
    rng = np.random.default_rng(0)
    print("| k | align (us) | scipy least_squares (us) | speed-up |")
    print("|---|---|---|---|")
    for k in (1, 2, 4, 8, 16):
        problems = [_problem(rng, k) for _ in range(200)]
        t0 = time.perf_counter()
        for i in range(repeats):
            align(*problems[i % 200])
        ours = (time.perf_counter() - t0) / repeats
        n_ref = max(20, repeats // 20)
        t0 = time.perf_counter()
        for i in range(n_ref):
            _scipy(*problems[i % 200])
        ref = (time.perf_counter() - t0) / n_ref
        print(f"| {k} | {ours * 1e6:.1f} | {ref * 1e6:.0f} | {ref / ours:.0f}x |")


def table3(trials: int) -> None:
    print(
        f"\nWhole-graph alignment, attachment positions with Gaussian noise (std per axis), {trials} trials:\n"
    )
    print("| task | noise (mm) | GD (rad) | RMSE (m) | CD (m) | PA |")
    print("|---|---|---|---|---|---|")
    for name in TASKS:
        task = load_task(name)
        clouds = part_clouds(task)
        for noise in (0.0, 0.5, 1.0, 2.0):
            m = noisy_alignment_metrics(task.graph, noise * 1e-3, clouds, trials=trials, seed=1)
            print(f"| {task.title} | {noise} | {m.gd:.4f} | {m.rmse:.4f} | {m.cd:.4f} | {m.pa:.3f} |")


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=20)
    parser.add_argument("--repeats", type=int, default=2000)
    args = parser.parse_args()
    speed(args.repeats)
    table3(args.trials)
