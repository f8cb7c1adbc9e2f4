"""Write the leaderboard's web page with every committed run on it (docs/leaderboard.html): the paper level's
full protocol, each other level's, and the assembly track, a button each: ``python benchmarks/site.py``.

Each view is the board its folder's last ``--report-only`` (or run) wrote from its records
(``leaderboard.json`` / ``assembly.json``); a folder without one is left out. The last view, "shipped
policies", holds every shipped policy's protocol evaluation beside the scripted strategies on the same
trials: per policy, the evaluation folder of its source run (``baselines/rl/RUN/evaluation*``) whose
records are of the newest simulation version, and of those the one with the most trials of the shipped
checkpoint.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

from connector_envs.benchmark.html import html_site
from connector_envs.benchmark.records import load_records, simulation_version
from connector_envs.registry import ENV_IDS, operation_descriptions
from connector_envs.strategies.shipped import policy_card, shipped_policies

ROOT = Path(__file__).resolve().parent.parent
#: The views, in the page's order: name, folder, board file, plot.
VIEWS = (
    ("paper", "leaderboard-full", "leaderboard.json", "leaderboard.png"),
    ("production", "leaderboard-production", "leaderboard.json", "leaderboard.png"),
    ("sensing", "leaderboard-sensing", "leaderboard.json", "leaderboard.png"),
    ("perception", "leaderboard-perception", "leaderboard.json", "leaderboard.png"),
    ("paper, Panda arm", "leaderboard-panda", "leaderboard.json", "leaderboard.png"),
    ("assembly track (paper)", "assembly-paper", "assembly.json", "assembly.png"),
)


def views(baselines: Path = ROOT / "baselines") -> list[tuple[str, dict, Path | None]]:
    out = []
    for name, folder, board, plot in VIEWS:
        path = baselines / folder / board
        if path.is_file():
            out.append((name, json.loads(path.read_text()), baselines / folder / plot))
    return out


#: The scripted strategies a policy's row stands beside, when its evaluation ran them.
SCRIPTED = ("hybrid", "grid", "spiral")


def _evaluation(source: str) -> tuple[Path, dict[str, Any], int] | None:
    """The evaluation of the checkpoint at ``source`` (a path under baselines/rl/RUN/): the folder, its
    board, and the simulation version of its policy records."""
    run = ROOT / Path(source).parts[0] / Path(source).parts[1] / Path(source).parts[2]
    name = f"policy:{source}"
    found = []
    for folder in sorted(run.glob("evaluation*")):
        board_path = folder / "leaderboard.json"
        if not board_path.is_file():
            continue
        board = json.loads(board_path.read_text())
        rows = [r for r in board["operations"] if r["strategy"] == name]
        if not rows:
            continue
        versions = {r.sim_version for r in load_records(folder / "trials.jsonl") if r.strategy == name}
        found.append((max(versions, default=0), rows[0]["trials"], folder, board))
    if not found:
        return None
    version, _, folder, board = max(found, key=lambda f: (f[0], f[1]))
    return folder, board, version


def policies_view() -> dict[str, Any]:
    """The shipped policies' board: a row per policy with its evaluation and the scripted rates beside."""
    rows = []
    for name in shipped_policies():
        card = policy_card(name)
        found = _evaluation(card["source"])
        if found is None:
            continue
        folder, board, version = found
        task, op = ENV_IDS[card["env"]], card["operation"]
        by = {r["strategy"]: r for r in board["operations"] if r["task"] == task and r["operation"] == op}
        policy = by[f"policy:{card['source']}"]
        current = simulation_version(task, policy["type"])
        rows.append(
            {
                "policy": name,
                "operation": operation_descriptions(task)[op],
                "task": task,
                "type": policy["type"],
                "perturbation": card["perturbation"],
                "trials": policy["trials"],
                "success": policy["success"],
                "ci95": policy["ci95"],
                "scripted": {s: [by[s]["success"], by[s]["ci95"]] for s in SCRIPTED if s in by},
                "evaluation": str(folder.relative_to(ROOT)),
                "sim_version": version,
                "current_sim_version": current,
                "description": card.get("description", ""),
            }
        )
    return {"track": "policies", "policies": rows, "scripted": list(SCRIPTED)}


def main(page: Path) -> list[str]:
    found = views()
    shipped = policies_view()
    if shipped["policies"]:
        found.append(("shipped policies", shipped, None))
    page.write_text(html_site(found))
    return [name for name, _, _ in found]


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--page", type=Path, default=ROOT / "docs" / "leaderboard.html")
    args = parser.parse_args()
    print("views:", ", ".join(main(args.page)), "->", args.page)
