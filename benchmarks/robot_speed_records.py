"""The Panda arm's speed against the floating gripper's from the committed full runs' own records: per
operation, simulated seconds (steps at 20 Hz) per wall second over all of its trials (every strategy), the
arm's over the floating gripper's. Indicative only: the two runs were made on different days under different
loads and no anchor was measured beside them (``benchmarks/env_speed.py --robots`` is the anchored measure).

Run: ``python benchmarks/robot_speed_records.py [--floating baselines/leaderboard-full] [--arm
baselines/leaderboard-panda]``.
"""

from __future__ import annotations

import argparse
from collections import defaultdict
from pathlib import Path

import numpy as np

from connector_envs.benchmark import load_records
from connector_envs.config import EnvConfig

ROOT = Path(__file__).resolve().parent.parent


def speeds(folder: Path) -> dict[tuple[str, int], float]:
    """Simulated seconds per wall second per (task, operation), over the folder's records."""
    control_period = 1.0 / EnvConfig().control_frequency
    sums: dict[tuple[str, int], list[float]] = defaultdict(lambda: [0.0, 0.0])
    for r in load_records(folder / "trials.jsonl"):
        if r.wall_time > 0:
            cell = sums[(r.task, r.operation)]
            cell[0] += r.steps * control_period
            cell[1] += r.wall_time
    return {k: sim / wall for k, (sim, wall) in sums.items()}


def main(floating: Path, arm: Path) -> str:
    f, a = speeds(floating), speeds(arm)
    ratio = {k: a[k] / f[k] for k in sorted(a) if k in f}
    v = np.array(list(ratio.values()))
    lines = [
        f"{len(v)} operations: the arm at {v.min():.2f}-{v.max():.2f} of the floating gripper's speed "
        f"(median {np.median(v):.2f})",
        *(
            f"  {task} op {op}: {ratio[(task, op)]:.2f} ({f[(task, op)]:.1f} -> {a[(task, op)]:.1f} sim s / wall s)"
            for task, op in sorted(ratio, key=ratio.get)
        ),
    ]
    return "\n".join(lines)


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--floating", type=Path, default=ROOT / "baselines" / "leaderboard-full")
    parser.add_argument("--arm", type=Path, default=ROOT / "baselines" / "leaderboard-panda")
    args = parser.parse_args()
    print(main(args.floating, args.arm))
