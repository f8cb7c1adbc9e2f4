"""Which real conditions move the scripted strategies off the ceiling (toward the harder protocol levels).

Each condition is the paper's protocol with one setting changed; on a fixed sample of operations (the four
that already separate strategies, and six at the ceiling: a dowel, mortise-tenon joints, screws), Spiral
and Hybrid run tuning seeds 0-9 in-process, and the oracle seeds 0-4 (a condition the oracle cannot solve
is no valid level). Nothing here is tuned: the values are the conditions' sourced figures
(docs/research/levels-sources.md). Writes ``--out`` (JSON, resumable: a row already there is not rerun)
and, beside it, the Markdown table it prints (``.md``).

Run: ``python benchmarks/condition_probe.py [--out docs/research/condition-probe.json]``.
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

from tqdm import tqdm

from connector_envs.benchmark.records import TrialKey
from connector_envs.benchmark.runner import run_trial
from connector_envs.env import AssemblyEnv
from connector_envs.protocol import PAPER, Protocol
from connector_envs.strategies import Oracle, run_episode

OPERATIONS = [
    ("lego_figure", 0),
    ("lego_figure", 3),
    ("lego_figure", 7),
    ("plane", 11),
    ("plane", 1),
    ("chair", 2),
    ("chair", 5),
    ("shoe_shelf", 1),
    ("shoe_shelf", 4),
    ("lego_figure", 4),
]
#: Each condition and where its value comes from.
CONDITIONS: dict[str, tuple[Protocol, str]] = {
    "paper": (PAPER, "the paper's protocol"),
    "latency=1": (
        PAPER.with_settings(latency=1),
        "50 ms: learned policies' sense-to-act delay is tens to hundreds of ms",
    ),
    "latency=3": (PAPER.with_settings(latency=3), "150 ms: the same range's upper part"),
    "insertion_budget=60": (
        PAPER.with_settings(insertion_budget=60),
        "3 s at 20 Hz: an industrial peg insertion's 2-3 s",
    ),
    "yaw 5 deg": (
        PAPER.with_settings(rotation_perturbation=0.0873),
        "AutoMate's socket rotation noise, 0.0873 rad",
    ),
    "yaw 5 deg, 3 mm reach": (
        PAPER.with_settings(rotation_perturbation=math.radians(5.0), rotation_reach=0.003),
        "the same, moving no point of the fixed component more than 3 mm (the perception level's yaw)",
    ),
}
STRATEGIES = ("spiral", "hybrid")
SEEDS, ORACLE_SEEDS = range(10), range(5)


def row(protocol: Protocol, task: str, operation: int) -> dict[str, int]:
    out = {
        s: sum(
            run_trial(TrialKey(task, operation, s, seed), protocol, isolate=False).success for seed in SEEDS
        )
        for s in STRATEGIES
    }
    env = AssemblyEnv(task, operation=operation, protocol=protocol)
    out["oracle"] = sum(bool(run_episode(env, Oracle(), seed=seed)[1]["is_success"]) for seed in ORACLE_SEEDS)
    env.close()
    return out


def markdown(results: dict[str, dict[str, int]]) -> str:
    header = "| operation | " + " | ".join(CONDITIONS) + " |"
    lines = [header, "|---" * (len(CONDITIONS) + 1) + "|"]
    for task, op in OPERATIONS:
        cells = []
        for name in CONDITIONS:
            r = results.get(f"{name}|{task}|{op}")
            cells.append("" if r is None else f"{r['spiral']} / {r['hybrid']} / {r['oracle']}")
        lines.append(f"| {task} op {op} | " + " | ".join(cells) + " |")
    notes = "; ".join(f"{name}: {why}" for name, (_, why) in CONDITIONS.items())
    return "\n".join(lines) + (
        f"\n\nSpiral / Hybrid successes of {len(SEEDS)} tuning seeds, oracle of {len(ORACLE_SEEDS)}. {notes}.\n"
    )


def main(out: Path) -> None:
    results: dict[str, dict[str, int]] = json.loads(out.read_text()) if out.is_file() else {}
    todo = [(n, t, o) for n in CONDITIONS for t, o in OPERATIONS if f"{n}|{t}|{o}" not in results]
    for name, task, op in tqdm(todo, desc="conditions x operations"):
        results[f"{name}|{task}|{op}"] = row(CONDITIONS[name][0], task, op)
        out.write_text(json.dumps(results, indent=1) + "\n")
    table = markdown(results)
    out.with_suffix(".md").write_text(
        "# The scripted strategies under single real conditions\n\n"
        f"Written by `python benchmarks/condition_probe.py --out {out}` from `{out.name}`.\n\n" + table
    )
    print(table)


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("docs/research/condition-probe.json"))
    main(parser.parse_args().out)
