"""What each speed change bought: ``env_speed.py``'s workloads run on the package as it was at each commit
of :data:`HISTORY` (a temporary git worktree per commit, this checkout's ``env_speed.py``), each against
the humanoid anchor measured in the same process, so the ratios are comparable across commits even on a
noisy machine.

Run from the repository root of a git checkout: ``python benchmarks/speed_history.py [--trials 2]
[--write docs/benchmarks.md]``.
"""

from __future__ import annotations

import argparse
import os
import re
import subprocess
import sys
import tempfile
from pathlib import Path

from docsection import write_section

#: (commit, env_speed.py options, what it changed), oldest first; "HEAD" is this checkout. The options
#: switch the later changes off again, so each row adds one change.
HISTORY: tuple[tuple[str, tuple[str, ...], str], ...] = (
    ("07bc7a6", (), "before (every body in every scene, MuJoCo's auto Jacobian, multiccd on)"),
    ("f3bf9f0", (), "a single-operation scene holds only its operation's bodies; sparse Jacobian"),
    ("HEAD", ("--fixture", "weld", "--multiccd", "on"), "the same, at HEAD (a control: should match)"),
    ("HEAD", ("--fixture", "weld"), "one contact point per pair of convex pieces during insertions"),
    ("HEAD", (), "the fixed component static (no joints, no fixture welds)"),
)
ROOT = Path(__file__).resolve().parent.parent
ROW = re.compile(r"^\| (\w+) \| (\d+) \| [\d.]+ \| ([\d.]+) \|")


def ratios(package_root: Path, trials: int, options: tuple[str, ...]) -> dict[tuple[str, int], float]:
    """Run env_speed.py against the package at ``package_root``; ratio to the anchor per workload."""
    env = {**os.environ, "PYTHONPATH": str(package_root)}
    out = subprocess.run(
        [sys.executable, str(ROOT / "benchmarks" / "env_speed.py"), "--trials", str(trials), *options],
        env=env,
        cwd=package_root,
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    return {(m[1], int(m[2])): float(m[3]) for line in out.splitlines() if (m := ROW.match(line))}


def main(trials: int) -> str:
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for commit, options, change in HISTORY:
            if commit == "HEAD":
                root = ROOT
            else:
                root = Path(tmp) / commit
                subprocess.run(
                    ["git", "worktree", "add", "--detach", str(root), commit],
                    cwd=ROOT,
                    check=True,
                    capture_output=True,
                )
            try:
                label = " ".join((commit, *options))
                rows.append((label, change, ratios(root, trials, options)))
            finally:
                if commit != "HEAD":
                    subprocess.run(["git", "worktree", "remove", "--force", str(root)], cwd=ROOT, check=True)
    workloads = list(rows[0][2])
    head = " | ".join(f"{t} op {o}" for t, o in workloads)
    lines = [
        f"Ratio to the anchor (sim s per wall s over the humanoid's), Grid Search, {trials} trials per "
        "operation on seeds 0-1; the factor is against the first row.",
        "",
        f"| commit and options | change | {head} |",
        "|---|---|" + "---|" * len(workloads),
    ]
    first = rows[0][2]
    for commit, change, r in rows:
        cells = " | ".join(f"{r[w]:.2f} ({r[w] / first[w]:.1f}x)" for w in workloads)
        lines.append(f"| {commit} | {change} | {cells} |")
    return "\n".join(lines)


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=2)
    parser.add_argument(
        "--write", type=Path, help="also write the table into this file's speed-history section"
    )
    args = parser.parse_args()
    table = main(args.trials)
    print(table)
    if args.write:
        write_section(args.write, "speed-history", table)
