"""The paper's Table 4 (Isaac Lab), and which boards stand beside it: what the report's tables, its chart and
the HTML page share."""

from __future__ import annotations

from collections import defaultdict
from typing import Any

from ..registry import operation_count

__all__ = ["PAPER_TABLE4", "beside_table4", "protocol_name"]

#: Table 4 of the paper (Isaac Lab): an anchor from a different simulator, not a target.
PAPER_TABLE4 = {
    "random": {"chair": 0.039, "shoe_shelf": 0.033, "plane": 0.015, "lego_figure": 0.157},
    "grid": {"chair": 0.733, "shoe_shelf": 0.760, "plane": 0.687, "lego_figure": 0.707},
    "hybrid": {"chair": 0.767, "shoe_shelf": 0.816, "plane": 0.737, "lego_figure": 0.750},
}


def protocol_name(board: dict[str, Any]) -> str:
    """The name of the protocol a board ran under (a board made before protocols had names: the paper's)."""
    return str((board.get("settings", {}).get("protocol") or {}).get("name", "paper"))


def beside_table4(board: dict[str, Any]) -> bool:
    """Whether the paper's Table 4 stands beside this board: it anchors the paper's protocol only, and its
    figures are each task's over all of its operations, so only a board of every operation of its tasks
    (not one operation's evaluation) stands beside them."""
    if protocol_name(board) != "paper":
        return False
    ops: dict[str, set[int]] = defaultdict(set)
    for row in board.get("operations", []):
        ops[row["task"]].add(row["operation"])
    return bool(ops) and all(len(v) == operation_count(t) for t, v in ops.items())
