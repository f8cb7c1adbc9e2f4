"""Write the leaderboard's web page with every committed run on it (docs/leaderboard.html): the paper level's
full protocol, each other level's, and the assembly track, a button each: ``python benchmarks/site.py``.

Each view is the board its folder's last ``--report-only`` (or run) wrote from its records
(``leaderboard.json`` / ``assembly.json``); a folder without one is left out.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from connector_envs.benchmark.html import html_site

ROOT = Path(__file__).resolve().parent.parent
#: The views, in the page's order: name, folder, board file, plot.
VIEWS = (
    ("paper", "leaderboard-full", "leaderboard.json", "leaderboard.png"),
    ("production", "leaderboard-production", "leaderboard.json", "leaderboard.png"),
    ("perception", "leaderboard-perception", "leaderboard.json", "leaderboard.png"),
    ("assembly track (paper)", "assembly-paper", "assembly.json", "assembly.png"),
)


def views(baselines: Path = ROOT / "baselines") -> list[tuple[str, dict, Path | None]]:
    out = []
    for name, folder, board, plot in VIEWS:
        path = baselines / folder / board
        if path.is_file():
            out.append((name, json.loads(path.read_text()), baselines / folder / plot))
    return out


def main(page: Path) -> list[str]:
    found = views()
    page.write_text(html_site(found))
    return [name for name, _, _ in found]


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--page", type=Path, default=ROOT / "docs" / "leaderboard.html")
    args = parser.parse_args()
    print("views:", ", ".join(main(args.page)), "->", args.page)
