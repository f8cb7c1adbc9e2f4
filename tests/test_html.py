"""The static leaderboard page: made from the records' board, with every strategy's row and interval,
the paper's rows, one drill-down per task, the plot inside it; and, where chromium is installed, sorted
by its own script in a real headless browser (benchmarks/html_check.py)."""

from __future__ import annotations

import importlib.util
import json
import re
import shutil
from html.parser import HTMLParser
from pathlib import Path

import pytest

from connector_envs.benchmark import run_leaderboard
from connector_envs.benchmark.html import html_page

FULL = Path(__file__).parent.parent / "baselines" / "leaderboard-full"


class _Cells(HTMLParser):
    """Text of every table row, per table id (or 'drill-N'), and the images."""

    def __init__(self):
        super().__init__()
        self.tables, self.images, self._table, self._row, self._n = {}, [], None, None, 0

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if tag == "table":
            self._table = a.get("id") or f"drill-{self._n}"
            self._n += a.get("id") is None
            self.tables[self._table] = []
        elif tag == "tr":
            self._row = []
        elif tag == "img":
            self.images.append(a["src"][:30])

    def handle_endtag(self, tag):
        if tag == "tr" and self._row is not None:
            self.tables[self._table].append(" ".join(self._row))
            self._row = None

    def handle_data(self, data):
        if self._row is not None and data.strip():
            self._row.append(data.strip())


def test_the_page_shows_every_strategy_the_paper_and_each_operation():
    board = json.loads((FULL / "leaderboard.json").read_text())
    page = _Cells()
    page.feed(html_page(board, FULL / "leaderboard.png"))
    rows = page.tables["tasks"][1:]
    assert [r.split()[0] for r in rows] == [*board["tasks"], "random", "grid", "hybrid"]
    grid = next(r for r in rows if r.startswith("grid ") and "paper" not in r)
    ci = board["tasks_ci95"]["grid"]["chair"]
    assert f"{board['tasks']['grid']['chair']:.3f} [{ci[0]:.2f}, {ci[1]:.2f}]" in grid
    assert "grid (paper, Isaac Lab) 0.733" in " ".join(rows)
    drills = [t for t in page.tables if t.startswith("drill")]
    assert len(drills) == 4 and len(page.tables["drill-0"]) == 1 + 22  # the chair's 22 operations
    assert page.images == ["data:image/png;base64,iVBORw0K"]  # the plot (a PNG), inside the page


def test_every_leaderboard_run_writes_its_page(tmp_path):
    run_leaderboard(
        tmp_path, tasks=["lego_figure"], strategies=["random"], trials=1, progress=False, isolate=False
    )
    text = (tmp_path / "leaderboard.html").read_text()
    assert (
        '<table id="tasks"' in text
        and "LEGO Figure" in text
        and "op 7: insert hips +2 onto torso (MT)" in text
    )


@pytest.mark.skipif(shutil.which("chromium") is None, reason="needs chromium (apt-get install chromium)")
def test_the_page_sorts_in_a_real_browser_and_renders(tmp_path):
    spec = importlib.util.spec_from_file_location(
        "html_check", FULL.parent.parent / "benchmarks" / "html_check.py"
    )
    html_check = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(html_check)
    board = json.loads((FULL / "leaderboard.json").read_text())
    page = tmp_path / "page.html"
    page.write_text(html_page(board, FULL / "leaderboard.png"))
    assert html_check.check(page, board, tmp_path) == []
    # positive control: a page whose script is broken fails the check
    page.write_text(re.sub(r"sortTable\(table, 1\);", "sortTable(table, 1); throw 0;", page.read_text()))
    assert any("did not run" in p for p in html_check.check(page, board, tmp_path))


def test_the_site_holds_each_run_as_a_view():
    from connector_envs.benchmark.html import html_site

    paper = json.loads((FULL / "leaderboard.json").read_text())
    assembly = {
        "track": "assembly",
        "trials": 2,
        "rows": [
            {
                "strategy": "grid",
                "task": "plane",
                "trials": 2,
                "success": 0.5,
                "ci95": [0.09, 0.91],
                "completed": 9.5,
                "operations": 12,
                "steps": 1000.0,
                "seconds": 50.0,
            }
        ],
        "sim_faults": {},
        "settings": {"trials": 2},
    }
    production = {**paper, "settings": {**paper["settings"], "protocol": {"name": "production", "sha": "x"}}}
    text = html_site([("paper", paper, None), ("production", production, None), ("assembly", assembly, None)])
    page = _Cells()
    page.feed(text)
    assert text.count('<section class="view"') == 3 and text.count("<button data-view=") == 3
    assert "grid (paper, Isaac Lab) 0.733" in " ".join(page.tables["tasks"])  # the paper level's anchor
    assert not any("Isaac Lab" in row for row in page.tables["tasks-1"])  # not beside another protocol's
    assert page.tables["tasks-2"][1] == "grid Plane 0.500 [0.09, 0.91] 9.5 of 12 1000 50 2"
    assert "showView" in text
    with pytest.raises(ValueError, match="distinct names"):
        html_site([("paper", paper, None), ("paper", paper, None)])


def test_table_4_stands_only_beside_the_papers_protocol():
    from connector_envs.benchmark import markdown

    paper = json.loads((FULL / "leaderboard.json").read_text())
    other = {**paper, "settings": {**paper["settings"], "protocol": {"name": "production", "sha": "x"}}}
    assert "(paper, Isaac Lab)" in markdown(paper)  # positive control
    assert "(paper, Isaac Lab)" not in markdown(other) and "Protocol production" in markdown(other)
    assert "an anchor, not a target" in html_page(paper) and "an anchor, not a target" not in html_page(other)


@pytest.mark.skipif(shutil.which("chromium") is None, reason="needs chromium (apt-get install chromium)")
def test_the_site_switches_views_in_a_real_browser(tmp_path):
    from connector_envs.benchmark.html import html_site

    paper = json.loads((FULL / "leaderboard.json").read_text())
    other = {**paper, "settings": {**paper["settings"], "protocol": {"name": "production", "sha": "x"}}}
    page = tmp_path / "site.html"
    site_spec = importlib.util.spec_from_file_location(
        "site_page", FULL.parent.parent / "benchmarks" / "site.py"
    )
    site = importlib.util.module_from_spec(site_spec)
    site_spec.loader.exec_module(site)
    views = [("paper", paper, None), ("production", other, None), ("policies", site.policies_view(), None)]
    page.write_text(html_site(views))
    spec = importlib.util.spec_from_file_location(
        "html_check", FULL.parent.parent / "benchmarks" / "html_check.py"
    )
    html_check = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(html_check)
    for view in ("paper", "production", "policies"):
        dom = html_check.chromium(
            "--virtual-time-budget=3000", "--dump-dom", page.resolve().as_uri() + f"#view-selftest={view}"
        ).stdout
        assert f'<pre id="selftest">shown: {view}</pre>' in dom


def test_the_plots_legend_covers_no_bar_and_operations_name_what_they_join():
    from connector_envs.benchmark.report import task_figure

    board = json.loads((FULL / "leaderboard.json").read_text())
    fig, ax = task_figure(board)
    fig.canvas.draw()
    legend = ax.get_legend().get_window_extent()
    bars = [b.get_window_extent() for b in ax.patches]
    assert len(bars) == 16 and not any(legend.overlaps(b) for b in bars)  # 4 strategies x 4 tasks
    ax.legend(fontsize=7, ncols=2)  # positive control: the legend where it was, inside the axes
    fig.canvas.draw()
    assert any(ax.get_legend().get_window_extent().overlaps(b) for b in bars)  # it covered LEGO's bars
    page = _Cells()
    page.feed(html_page(board, FULL / "leaderboard.png"))
    assert page.tables["drill-3"][1].startswith("op 0: insert hand_left onto arm_left (MT)")  # LEGO op 0


def test_the_site_shows_every_shipped_policy_beside_the_scripted_rows():
    """Each shipped policy's row is its evaluation's records recounted (not typed), beside the scripted
    strategies of the same trials; a policy evaluated on an older simulation version says so."""
    from connector_envs.benchmark.html import html_site
    from connector_envs.benchmark.records import load_records
    from connector_envs.strategies.shipped import policy_card, shipped_policies

    spec = importlib.util.spec_from_file_location("site_page", FULL.parent.parent / "benchmarks" / "site.py")
    site = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(site)
    view = site.policies_view()
    assert [r["policy"] for r in view["policies"]] == list(shipped_policies())
    for row in view["policies"]:
        source = f"policy:{policy_card(row['policy'])['source']}"
        records = load_records(FULL.parent.parent / row["evaluation"] / "trials.jsonl")
        mine = [r for r in records if r.strategy == source]
        assert len(mine) == row["trials"] and sum(r.success for r in mine) / len(mine) == row["success"]
        hybrid = [r for r in records if r.strategy == "hybrid"]
        assert {r.seed for r in hybrid} >= {r.seed for r in mine}  # the same trials, paired
    older = {r["policy"] for r in view["policies"] if r["sim_version"] < r["current_sim_version"]}
    assert "shoe-shelf-op1" in older and "plane-op9" not in older  # screws moved to version 3; MT did not
    page = _Cells()
    page.feed(html_site([("shipped policies", view, None)]))
    rows = page.tables["tasks"][1:]
    assert len(rows) == len(view["policies"]) and any("(older)" in r for r in rows)
    assert rows[0].startswith("chair-op5-ppo Chair op 5: insert front_rail")
