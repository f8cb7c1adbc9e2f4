"""The leaderboard page in a real headless browser (Debian's chromium): its script sorts the task table
(the page's ``#selftest``: the order it prints must be the table's, sorted by the first task), and a
screenshot of it is not blank and shows the table. Exits 1 on a failure.

    python benchmarks/html_check.py --board baselines/leaderboard-full --out out/html_check

Needs ``chromium`` (``apt-get install chromium``); the page itself needs nothing beside it.
"""

from __future__ import annotations

import argparse
import json
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

FLAGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
]


def chromium(*args: str) -> subprocess.CompletedProcess:
    exe = shutil.which("chromium") or shutil.which("chromium-browser")
    if exe is None:
        sys.exit("no chromium on PATH: apt-get install chromium")
    with tempfile.TemporaryDirectory() as profile:
        return subprocess.run(
            [exe, *FLAGS, f"--user-data-dir={profile}", *args], capture_output=True, text=True, timeout=120
        )


def check(page: Path, board: dict, out: Path) -> list[str]:
    """What is wrong with ``page`` in the browser (an empty list: nothing)."""
    import matplotlib.image as mpimg

    problems = []
    dom = chromium("--virtual-time-budget=3000", "--dump-dom", page.resolve().as_uri() + "#selftest").stdout
    found = re.search(r'<pre id="selftest">sorted: (.*?)</pre>', dom)
    first = board["settings"]["tasks"][0]
    expected = sorted(board["tasks"], key=lambda s: -board["tasks"][s][first])
    if found is None:
        problems.append("the page's script did not run (no self-test output in the DOM)")
    else:
        order = [s for s in found.group(1).split(" | ") if "(paper" not in s]
        if order != expected:
            problems.append(f"sorted by {first}: {order}, expected {expected}")
    shot = out / "leaderboard_page.png"
    chromium("--window-size=1280,1600", f"--screenshot={shot}", page.resolve().as_uri())
    if not shot.is_file():
        return [*problems, "no screenshot"]
    img = mpimg.imread(shot)[..., :3]
    ink = float((img.mean(axis=2) < 0.5).mean())  # dark pixels: text and lines
    top = float((img[:400].mean(axis=2) < 0.5).mean())
    if not 0.002 < ink < 0.5:
        problems.append(f"the screenshot looks blank or broken ({ink:.4f} of it dark)")
    if top < 0.002:
        problems.append("no text at the top of the page")
    print(f"screenshot {shot}: {img.shape[1]}x{img.shape[0]}, {ink:.3f} dark, {top:.3f} in the top 400 px")
    return problems


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--board", default="baselines/leaderboard-full", help="a leaderboard folder")
    p.add_argument("--out", default="out/html_check")
    args = p.parse_args()
    folder, out = Path(args.board), Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    board = json.loads((folder / "leaderboard.json").read_text())
    page = folder / "leaderboard.html"
    problems = check(page, board, out)
    for line in problems:
        print("FAIL:", line)
    print("OK: sorted in the browser, screenshot shows the page" if not problems else "")
    sys.exit(1 if problems else 0)


if __name__ == "__main__":
    main()
