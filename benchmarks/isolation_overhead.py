"""What the confined process per trial costs (#28 item 5): the same trials in-process (the anchor) and
isolated (a fresh confined process per trial, forked from the fork server, the next one started ahead),
on ``--workers`` workers (1 by default), public seeds so both runs are the same trials. Printed as the
isolated run's wall time over the anchor's, measured in the same run.

Run: ``python benchmarks/isolation_overhead.py [--trials 3] [--tasks plane chair] [--workers 2]``.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from connector_envs.benchmark import run_leaderboard


def main(trials: int, tasks: list[str], workers: int) -> None:
    kw = {"tasks": tasks, "strategies": ["grid", "spiral"], "trials": trials, "progress": False}
    seconds = {}
    for isolate in (False, True):
        with tempfile.TemporaryDirectory() as tmp:
            t0 = time.perf_counter()
            board = run_leaderboard(Path(tmp), workers=workers, isolate=isolate, seeds="public", **kw)
            seconds[isolate] = time.perf_counter() - t0
    n = board["trials"]
    print(f"{n} trials ({', '.join(tasks)}; grid and spiral; {trials} per operation), {workers} workers")
    print(f"in-process (anchor): {seconds[False]:.1f} s, {seconds[False] / n * 1000:.0f} ms a trial")
    print(f"isolated, a fresh confined process per trial: {seconds[True]:.1f} s")
    print(f"overhead: {seconds[True] / seconds[False]:.3f}x the anchor (goal: under 1.15x)")


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=3)
    parser.add_argument("--tasks", nargs="+", default=["plane", "chair"])
    parser.add_argument("--workers", type=int, default=1)
    args = parser.parse_args()
    main(args.trials, args.tasks, args.workers)
