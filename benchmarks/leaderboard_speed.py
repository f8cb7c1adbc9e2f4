"""Leaderboard throughput: trials per second with 1 and 2 workers, processes against threads (MuJoCo
releases the GIL in mj_step, so threads can scale too), strategies isolated in their own process (the
default) against in-process.

Run: ``python benchmarks/leaderboard_speed.py [--trials 3]``.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from connector_envs.benchmark import run_leaderboard


def main(trials: int) -> None:
    kw = {"tasks": ["plane"], "strategies": ["grid"], "trials": trials, "progress": False}
    print("| backend | workers | strategies | trials | seconds | trials/s | speed-up |")
    print("|---|---|---|---|---|---|---|")
    base = None
    runs = (
        ("process", 1, True),
        ("process", 1, False),
        ("process", 2, True),
        ("process", 2, False),
        ("thread", 2, False),
    )
    for backend, workers, isolate in runs:
        with tempfile.TemporaryDirectory() as tmp:
            t0 = time.perf_counter()
            board = run_leaderboard(Path(tmp), workers=workers, backend=backend, isolate=isolate, **kw)
            dt = time.perf_counter() - t0
        rate = board["trials"] / dt
        base = base or rate
        where = "isolated" if isolate else "in-process"
        print(
            f"| {backend} | {workers} | {where} | {board['trials']} | {dt:.1f} | {rate:.2f} | {rate / base:.2f}x |"
        )


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=3)
    main(parser.parse_args().trials)
