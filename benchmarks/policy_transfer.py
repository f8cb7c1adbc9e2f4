"""What the shipped policies keep on the Franka Panda: each policy of ``policies/`` on its own operation,
under the protocol it was trained with, once with the floating gripper it was trained on and once with the
arm (``robot="panda"``: the policy reads the arm's observation through the contract view, its first 23
fields), on the same trials (the leaderboard's seeds from 10 000, public seed rule: a measurement, not a
leaderboard entry). Success counts, the pairs one embodiment solved and the other did not, and the exact
McNemar p-value. Run from the repository root::

    python benchmarks/policy_transfer.py [--trials 20] [--workers 2] [--write docs/rl.md]

``--write`` replaces the ``policy-transfer`` section of that file (the command that made it included).
"""

from __future__ import annotations

import argparse
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from docsection import write_section
from scipy.stats import binomtest
from tqdm import tqdm

from connector_envs.benchmark.records import TrialKey
from connector_envs.benchmark.runner import run_trial
from connector_envs.benchmark.seeds import FIRST_LEADERBOARD_SEED
from connector_envs.registry import task_name
from connector_envs.strategies.policy_files import run_config, trained_protocol
from connector_envs.strategies.shipped import shipped_policies

ROBOTS = ("floating", "panda")


def _trial(args: tuple) -> tuple[str, str, int, bool, str]:
    name, task, op, robot, seed, protocol = args
    record = run_trial(TrialKey(task, op, f"policy:{name}", seed), protocol.with_settings(robot=robot), False)
    return name, robot, seed, record.success, record.sim_fault or record.strategy_fault


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=20)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--write", type=Path, help="replace this file's policy-transfer section")
    args = parser.parse_args()
    jobs, where = [], {}
    for name, model in shipped_policies().items():
        _, config = run_config(model)
        task, op, protocol = task_name(config["env"]), int(config["operation"]), trained_protocol(config)
        where[name] = (task, op, protocol)
        for robot in ROBOTS:
            jobs += [
                (name, task, op, robot, FIRST_LEADERBOARD_SEED + i, protocol) for i in range(args.trials)
            ]
    with ProcessPoolExecutor(args.workers) as pool:
        results = list(tqdm(pool.map(_trial, jobs, chunksize=4), total=len(jobs), desc="trials"))
    won = {(n, r, s): ok for n, r, s, ok, _ in results}
    faults = {
        (n, r): sum(1 for m, q, _, _, f in results if (m, q) == (n, r) and f) for n in where for r in ROBOTS
    }
    lines = [
        f"`python benchmarks/policy_transfer.py --trials {args.trials}`: each shipped policy on its operation"
        f" under its training protocol, seeds {FIRST_LEADERBOARD_SEED}-{FIRST_LEADERBOARD_SEED + args.trials - 1}"
        " (the same trials on both embodiments; the arm's observation read through the contract view).",
        "",
        "| policy | operation | protocol | floating | Panda | only floating | only Panda | McNemar p | faults (f / P) |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for name, (task, op, protocol) in where.items():
        seeds = [FIRST_LEADERBOARD_SEED + i for i in range(args.trials)]
        f = [won[(name, "floating", s)] for s in seeds]
        p = [won[(name, "panda", s)] for s in seeds]
        only_f = sum(a and not b for a, b in zip(f, p, strict=True))
        only_p = sum(b and not a for a, b in zip(f, p, strict=True))
        pvalue = binomtest(only_f, only_f + only_p, 0.5).pvalue if only_f + only_p else 1.0
        lines.append(
            f"| {name} | {task} op {op} | {protocol.name} | {sum(f)}/{len(seeds)} | {sum(p)}/{len(seeds)} | "
            f"{only_f} | {only_p} | {pvalue:.3g} | {faults[(name, 'floating')]} / {faults[(name, 'panda')]} |"
        )
    text = "\n".join(lines)
    print(text)
    if args.write:
        write_section(args.write, "policy-transfer", text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
