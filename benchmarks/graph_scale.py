"""Validation and planning time against graph size: near-linear is the goal (#15 item 6).

    python benchmarks/graph_scale.py [--sizes 1000 2000 5000 10000]

For each size a synthetic hierarchical graph (``tests/graphgen.py``: 2-16 children per sub-assembly, chains
plus extra edges, mixed connector types) is loaded (parsed and validated) and planned. Times are printed
against an anchor measured in the same run: ``json.loads`` of the same graph's text (itself linear), so the
ratio column stays flat when validation and planning scale like the input does.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from connector_envs.graph import load_graph  # noqa: E402
from tests.graphgen import deep_graph, wide_graph  # noqa: E402


def timed(fn) -> float:
    t = time.perf_counter()
    fn()
    return time.perf_counter() - t


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--sizes", nargs="+", type=int, default=[1000, 2000, 5000, 10000])
    args = p.parse_args(argv)
    print(
        "| graph | parts | json.loads (s) | load + validate (s) | plan (s) | (validate + plan) / json.loads |"
    )
    print("|---|---|---|---|---|---|")
    cases = [(f"wide {n}", wide_graph(n, 8, 0)) for n in args.sizes] + [("deep 1000", deep_graph(1000))]
    for name, data in cases:
        text = json.dumps(data)
        anchor = min(timed(lambda t=text: json.loads(t)) for _ in range(3))
        t0 = time.perf_counter()
        graph = load_graph(json.loads(text))
        load = time.perf_counter() - t0
        plan = timed(graph.operations)
        ratio = (load + plan) / anchor
        print(f"| {name} | {len(data['parts'])} | {anchor:.3f} | {load:.2f} | {plan:.2f} | {ratio:.0f} |")


if __name__ == "__main__":
    main()
