"""Rerun a sample of committed trial records and check that they come out the same.

Trials are deterministic for a seed, so a change that is meant to preserve behaviour (a refactor) must
reproduce every record exactly; a change to physics, geometry or a strategy shows here how many records
moved. Run from the repository root::

    python benchmarks/reproduce_records.py [--records baselines/leaderboard-full/trials.jsonl] [--per-cell 2]
    python benchmarks/reproduce_records.py --records benchmarks/reference_trials.jsonl --all --workers 2

``--per-cell`` records are taken per (task, strategy, operation type), the first by seed, so every
task, strategy and connector type is covered (``--all``: every record); exits 1 when any record differs.
A success that flips is listed as such: a physics or speed change must explain each one.

Exact reproduction holds on the CPU that made the records. On another CPU a trial can come out the same
(steps, fastening, success) with errors that differ from the sixth digit on: measured on an AMD EPYC host
against records made elsewhere, 6 of 32 sampled records (all six screw trials of the sample) did, none
flipped. The assembly track's long episodes carry such a difference on and let it grow: of its plane and
LEGO records (made on 2026-12-20 on another host), 6 sampled differ here in steps as well (1 560 -> 975 for
one), none flipped, and the very commit that made them gives this host's numbers, not theirs; its shoe
shelf records, made here, reproduce 4 of 4. So a refactor is checked on one machine against records made
there, or against a run of the base commit on that machine.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections import defaultdict
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from docsection import write_section

from connector_envs.benchmark.leaderboard import SETTINGS_FILE
from connector_envs.benchmark.records import TrialKey, load_records, protocol_of_record
from connector_envs.benchmark.runner import run_trial
from connector_envs.benchmark.seal import secrets_of
from connector_envs.protocol import get_protocol

FIELDS = ("success", "fastened", "steps", "translation_error", "rotation_error")
#: What a trial's outcome is, as against its errors' last digits.
OUTCOME = ("success", "fastened", "steps")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--records", type=Path, default=Path("baselines/leaderboard-full/trials.jsonl"))
    parser.add_argument("--per-cell", type=int, default=2)
    parser.add_argument("--all", action="store_true", help="rerun every record")
    parser.add_argument("--workers", type=int, default=1)
    parser.add_argument("--write", type=Path, help="also write a summary into this file's validity section")
    args = parser.parse_args()
    cells = defaultdict(list)
    for r in sorted(load_records(args.records), key=lambda r: (r.seed, r.operation)):
        cell = cells[(r.task, r.strategy, r.operation_type)]
        if len(cell) < args.per_cell and all(o.operation != r.operation for o in cell):
            cell.append(r)
    sample = [r for cell in cells.values() for r in cell]
    if args.all:
        sample = sorted(load_records(args.records), key=lambda r: (r.task, r.operation, r.strategy, r.seed))
    # a sealed record reruns with its run's revealed secret (settings.json); one whose secret is not revealed
    # (its run is not complete) cannot be reproduced yet and is left out
    settings = args.records.parent / SETTINGS_FILE
    saved = json.loads(settings.read_text()) if settings.is_file() else {}
    secrets = secrets_of(saved)
    run_protocol = get_protocol(saved["protocol"]) if "protocol" in saved else None
    unrevealed = [r for r in sample if r.seal and r.seal not in secrets]
    if unrevealed:
        print(f"{len(unrevealed)} sealed records left out: their run's secret is not revealed yet")
    sample = [r for r in sample if not r.seal or r.seal in secrets]
    keys = [TrialKey(r.task, r.operation, r.strategy, r.seed) for r in sample]
    with ProcessPoolExecutor(args.workers) as pool:
        rerun = list(
            pool.map(
                run_trial,
                keys,
                [protocol_of_record(r, run_protocol) for r in sample],
                [True] * len(sample),
                [secrets.get(r.seal) for r in sample],
                chunksize=4,
            )
        )
    differ = flipped = outcome_only = 0
    flips = []
    for r, new in zip(sample, rerun, strict=True):
        same = all(math.isclose(getattr(new, f), getattr(r, f), rel_tol=1e-9, abs_tol=1e-12) for f in FIELDS)
        differ += not same
        # the same trial (steps, fastening, success) with errors that moved in their last digits: what
        # another CPU's floating point gives (the contact dynamics amplify a rounding difference)
        outcome_only += not same and all(getattr(new, f) == getattr(r, f) for f in OUTCOME)
        flipped += new.success != r.success
        if new.success != r.success:
            flips.append((r, new))
        mark = (
            "same"
            if same
            else "DIFFERS "
            + ", ".join(
                f"{f} {getattr(r, f)} -> {getattr(new, f)}"
                for f in FIELDS
                if getattr(new, f) != getattr(r, f)
            )
        )
        print(f"{r.task} op {r.operation} {r.strategy} seed {r.seed}: {mark}")
    print(
        f"{len(sample) - differ} of {len(sample)} records reproduced; success flipped in {flipped}; "
        f"{outcome_only} of the others the same trial (steps, fastening, success) with errors that differ"
    )
    if args.write:
        write_section(args.write, "validity", summary(args.records, sample, differ, flips))
    return 1 if differ else 0


def summary(records: Path, sample: list, differ: int, flips: list) -> str:
    """Markdown: how many records reproduced, and every flipped success."""
    to_success = sum(new.success for _, new in flips)
    lines = [
        f"Rerun of the {len(sample)} records of `{records}`: {len(sample) - differ} reproduced exactly; "
        f"{len(flips)} successes flipped ({to_success} to success, {len(flips) - to_success} to failure); "
        f"{sum(r.success for r in sample)} successes then, "
        f"{sum(r.success for r in sample) + 2 * to_success - len(flips)} now.",
    ]
    if flips:
        lines += ["", "| task | op | strategy | seed | then: steps, error (mm) | now: steps, error (mm) |"]
        lines.append("|---|---|---|---|---|---|")
        for r, new in flips:
            lines.append(
                f"| {r.task} | {r.operation} | {r.strategy} | {r.seed} | {r.steps}, "
                f"{r.translation_error * 1e3:.2f} | {new.steps}, {new.translation_error * 1e3:.2f} |"
            )
    return "\n".join(lines)


if __name__ == "__main__":
    sys.exit(main())
