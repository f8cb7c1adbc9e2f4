"""The leaderboard as one static web page (``leaderboard.html``): the task table with 95 % intervals and
the paper's Table 4 rows, sortable by any column, each task's operations one click away, the plot embedded,
no file or network needed beside it.

Sorting runs in the page's own script; opened with ``#selftest`` the page sorts its task table by the
first task column and writes the resulting order into ``<pre id="selftest">`` (what
``benchmarks/html_check.py`` reads back from a real headless browser).
"""

from __future__ import annotations

import base64
import html
from pathlib import Path
from typing import Any

from ..registry import TITLES
from .report import PAPER_TABLE4

STYLE = """
body { font-family: system-ui, sans-serif; margin: 2em auto; max-width: 72em; color: #222; }
table { border-collapse: collapse; margin: 0.5em 0 1.5em; }
th, td { padding: 0.3em 0.8em; border-bottom: 1px solid #ddd; text-align: right; }
th:first-child, td:first-child { text-align: left; }
th { cursor: pointer; background: #f3f3f3; user-select: none; }
th.sorted-desc::after { content: " \\25BC"; } th.sorted-asc::after { content: " \\25B2"; }
tr.paper td { color: #777; font-style: italic; }
td .ci { color: #888; font-size: 0.85em; }
details { margin: 0.3em 0; } summary { cursor: pointer; font-weight: 600; }
img { max-width: 100%; }
"""

SCRIPT = """
function sortTable(table, column) {
  const body = table.tBodies[0];
  const header = table.tHead.rows[0].cells[column];
  const desc = !header.classList.contains('sorted-desc');
  for (const th of table.tHead.rows[0].cells) th.classList.remove('sorted-desc', 'sorted-asc');
  header.classList.add(desc ? 'sorted-desc' : 'sorted-asc');
  const rows = Array.from(body.rows);
  const key = r => {
    const v = r.cells[column].dataset.value;
    return v === undefined ? r.cells[column].textContent : parseFloat(v);
  };
  rows.sort((a, b) => { const x = key(a), y = key(b); const c = x < y ? -1 : x > y ? 1 : 0; return desc ? -c : c; });
  for (const r of rows) body.appendChild(r);
}
document.querySelectorAll('table.sortable').forEach(table => {
  Array.from(table.tHead.rows[0].cells).forEach((th, i) => th.addEventListener('click', () => sortTable(table, i)));
});
if (location.hash === '#selftest') {
  const table = document.getElementById('tasks');
  sortTable(table, 1);
  document.getElementById('selftest').textContent =
    'sorted: ' + Array.from(table.tBodies[0].rows).map(r => r.cells[0].textContent).join(' | ');
}
"""


def _cell(value: float | None, ci: list[float] | None = None) -> str:
    if value is None:
        return '<td data-value="-1">-</td>'
    interval = f' <span class="ci">[{ci[0]:.2f}, {ci[1]:.2f}]</span>' if ci else ""
    return f'<td data-value="{value:.6f}">{value:.3f}{interval}</td>'


def html_page(
    board: dict[str, Any], plot_png: Path | None = None, title: str = "connector-envs leaderboard"
) -> str:
    """The page for a leaderboard dictionary (:func:`~connector_envs.benchmark.report.aggregate`'s)."""
    settings = board.get("settings", {})
    tasks = list(settings.get("tasks") or sorted({r["task"] for r in board["operations"]}))
    e = html.escape
    head = "".join(f"<th>{e(TITLES.get(t, t))}</th>" for t in tasks)
    rows = []
    for strategy, rates in board["tasks"].items():
        cis = board.get("tasks_ci95", {}).get(strategy, {})
        cells = "".join(_cell(rates.get(t), cis.get(t)) for t in tasks)
        rows.append(f"<tr><td>{e(strategy)}</td>{cells}</tr>")
    for strategy, rates in PAPER_TABLE4.items():
        if strategy in board["tasks"]:
            cells = "".join(_cell(rates.get(t)) for t in tasks)
            rows.append(f'<tr class="paper"><td>{e(strategy)} (paper, Isaac Lab)</td>{cells}</tr>')
    drill = []
    for t in tasks:
        ops = [r for r in board["operations"] if r["task"] == t]
        strategies = list(dict.fromkeys(r["strategy"] for r in ops))
        numbers = sorted({r["operation"] for r in ops})
        by = {(r["strategy"], r["operation"]): r for r in ops}
        body = []
        for k in numbers:
            kind = next(r["type"] for r in ops if r["operation"] == k)
            cells = "".join(
                _cell(by[(s, k)]["success"], by[(s, k)]["ci95"]) if (s, k) in by else _cell(None)
                for s in strategies
            )
            body.append(f'<tr><td data-value="{k}">op {k} ({e(kind)})</td>{cells}</tr>')
        drill.append(
            f"<details><summary>{e(TITLES.get(t, t))}: {len(numbers)} operations</summary>"
            f'<table class="sortable"><thead><tr><th>operation</th>'
            + "".join(f"<th>{e(s)}</th>" for s in strategies)
            + f"</tr></thead><tbody>{''.join(body)}</tbody></table></details>"
        )
    faults = sum(n for v in board.get("sim_faults", {}).values() for n in v.values())
    per_op = settings.get("trials", "?")
    bound = settings.get("perturbation", 0.003) * 1000
    image = ""
    if plot_png is not None and plot_png.is_file():
        data = base64.b64encode(plot_png.read_bytes()).decode()
        image = f'<h2>Plot</h2><img alt="success per task and strategy" src="data:image/png;base64,{data}">'
    return f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>{e(title)}</title>
<meta name="viewport" content="width=device-width, initial-scale=1"><style>{STYLE}</style></head>
<body>
<h1>{e(title)}</h1>
<p>{board["trials"]} trials ({per_op} per operation and strategy), hidden offset bound {bound:g} mm, seeds from
{settings.get("seed", "?")}; {faults} ended in a simulator fault (counted apart). Success rate per task with
its 95 % Wilson interval; click a column to sort. The paper's rows (italic) come from a different
simulator (Isaac Lab): an anchor, not a target.</p>
<table id="tasks" class="sortable"><thead><tr><th>strategy</th>{head}</tr></thead>
<tbody>{"".join(rows)}</tbody></table>
<h2>Per operation</h2>
{"".join(drill)}
{image}
<pre id="selftest"></pre>
<script>{SCRIPT}</script>
</body></html>
"""
