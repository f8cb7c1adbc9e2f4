"""Synthetic assembly graphs of any size and shape (valid by construction), for scale and equivalence tests."""

from __future__ import annotations

import random
from typing import Any

CONNECTORS = [
    {"id": "dowel_8x30", "type": "dowel", "diameter": 0.008, "length": 0.03},
    {"id": "screw_4x40", "type": "screw", "diameter": 0.004, "length": 0.04, "pitch": 0.0018},
]
KINDS = {
    "mortise_tenon": ("mortise", "tenon"),
    "dowel": ("hole", "hole"),
    "screw": ("screw_hole", "screw_hole"),
}


class _Builder:
    def __init__(self, seed: int):
        self.rng = random.Random(seed)
        self.parts: list[dict[str, Any]] = []
        self.assemblies: list[dict[str, Any]] = []
        self.composition: list[list[str]] = []
        self.connections: list[dict[str, Any]] = []
        self.leaf_of: dict[str, list[str]] = {}  # node -> parts under it
        self.n_instances = 0

    def part(self) -> str:
        pid = f"p{len(self.parts)}"
        self.parts.append({"id": pid, "name": pid, "attachments": []})
        self.leaf_of[pid] = [pid]
        return pid

    def assembly(self, children: list[str]) -> str:
        aid = f"s{len(self.assemblies)}"
        self.assemblies.append({"id": aid, "name": aid})
        self.composition += [[aid, c] for c in children]
        self.leaf_of[aid] = [p for c in children for p in self.leaf_of[c]]
        # a chain joins the children into one component, plus a few extra edges between siblings
        pairs = [(children[i], children[i + 1]) for i in range(len(children) - 1)]
        extra = {tuple(sorted(self.rng.sample(children, 2))) for _ in range(len(children) // 3)}
        for a, b in pairs + sorted(extra - {tuple(sorted(p)) for p in pairs}):
            self.edge(a, b)
        return aid

    def _attachment(self, node: str, kind: str) -> tuple[str, str]:
        part = self.rng.choice(self.leaf_of[node])
        p = self.parts[int(part[1:])]
        aid = f"a{len(p['attachments'])}"
        p["attachments"].append(
            {
                "id": aid,
                "kind": kind,
                "position": [0.01 * len(p["attachments"]), 0.0, 0.0],
                "normal": [0, 0, 1],
            }
        )
        return part, aid

    def edge(self, a: str, b: str) -> None:
        instances = []
        for _ in range(self.rng.choice((1, 1, 2))):
            ctype = self.rng.choice(tuple(KINDS))
            k1, k2 = KINDS[ctype]
            (p1, a1), (p2, a2) = self._attachment(a, k1), self._attachment(b, k2)
            connector = {"mortise_tenon": None, "dowel": "dowel_8x30", "screw": "screw_4x40"}[ctype]
            instances.append(
                {
                    "id": f"c{self.n_instances}",
                    "type": ctype,
                    "connector": connector,
                    "attachment_1": {"part": p1, "point": a1},
                    "attachment_2": {"part": p2, "point": a2},
                }
            )
            self.n_instances += 1
        self.connections.append({"nodes": [a, b], "instances": instances})

    def graph(self, name: str) -> dict[str, Any]:
        return {
            "schema_version": 1,
            "name": name,
            "connectors": CONNECTORS,
            "parts": self.parts,
            "assemblies": self.assemblies,
            "composition": self.composition,
            "equivalence": [],
            "connections": self.connections,
        }


def wide_graph(n_parts: int, branching: int = 8, seed: int = 0) -> dict[str, Any]:
    """``n_parts`` parts grouped ``branching`` (2 to 2 * branching) at a time, level by level, up to one root."""
    b = _Builder(seed)
    level = [b.part() for _ in range(n_parts)]
    while len(level) > 1:
        nxt, i = [], 0
        while i < len(level):
            k = min(len(level) - i, b.rng.randint(2, 2 * branching))
            if len(level) - i - k == 1:  # never leave a single node behind
                k += 1
            nxt.append(b.assembly(level[i : i + k]))
            i += k
        level = nxt
    return b.graph(f"wide_{n_parts}")


def deep_graph(depth: int, seed: int = 0) -> dict[str, Any]:
    """A caterpillar ``depth`` levels deep: every sub-assembly is one part and the sub-assembly below."""
    b = _Builder(seed)
    node = b.part()
    for _ in range(depth):
        node = b.assembly([b.part(), node])
    return b.graph(f"deep_{depth}")
