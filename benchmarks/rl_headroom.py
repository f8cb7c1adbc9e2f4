"""Where a learned policy can beat the Hybrid at all under the protocol: per connection type, the
operations of the committed full protocol (100 trials each, seeds 10 000+) ranked by the Hybrid's
failures, with the smallest exact McNemar p a policy could reach there (one that solves every trial the
Hybrid fails and loses none: ``2 * 0.5 ** failures``). Where the Hybrid fails at most 4 of 100, no policy
can beat it at p < 0.05 on those trials. Writes the ``rl-headroom`` section of docs/rl.md.

    python benchmarks/rl_headroom.py
"""

from __future__ import annotations

from collections import defaultdict
from pathlib import Path

from docsection import write_section

from connector_envs.benchmark import load_records
from connector_envs.benchmark.records import is_current

ROOT = Path(__file__).resolve().parent.parent
RECORDS = ROOT / "baselines" / "leaderboard-full" / "trials.jsonl"
ALPHA = 0.05


def best_p(failures: int) -> float:
    """The exact two-sided McNemar p of ``failures`` discordant pairs, all won by the other side."""
    return min(1.0, 2 * 0.5**failures)


def headroom(path: Path = RECORDS, strategy: str = "hybrid") -> dict[str, list[tuple[str, int, int, int]]]:
    """Connection type -> [(task, operation, trials, failures)], most failures first."""
    tally: dict[tuple[str, str, int], list[int]] = defaultdict(lambda: [0, 0])
    for r in load_records(path):
        if r.strategy == strategy and is_current(r) and r.perturbation == 0.003 and not r.sim_fault:
            t = tally[(r.operation_type, r.task, r.operation)]
            t[0] += 1
            t[1] += not r.success
    out: dict[str, list[tuple[str, int, int, int]]] = defaultdict(list)
    for (kind, task, op), (trials, failures) in tally.items():
        out[kind].append((task, op, trials, failures))
    return {k: sorted(v, key=lambda row: (-row[3], row[0], row[1])) for k, v in sorted(out.items())}


def markdown(table: dict[str, list[tuple[str, int, int, int]]]) -> str:
    lines = [
        "| connection type | operations | the Hybrid's weakest (failures of 100) | smallest reachable p | "
        f"operations where p < {ALPHA} is reachable |",
        "|---|---|---|---|---|",
    ]
    for kind, rows in table.items():
        task, op, trials, failures = rows[0]
        reachable = [f"{t} {o}" for t, o, n, f in rows if best_p(f) < ALPHA]
        lines.append(
            f"| {kind} | {len(rows)} | {task} {op} ({failures} of {trials}) | {best_p(failures):.3g} | "
            f"{', '.join(reachable) or 'none'} |"
        )
    return "\n".join(lines)


def main() -> None:
    text = markdown(headroom())
    print(text)
    write_section(ROOT / "docs" / "rl.md", "rl-headroom", text)


if __name__ == "__main__":
    main()
