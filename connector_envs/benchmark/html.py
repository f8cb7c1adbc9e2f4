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

from ..registry import TASKS, TITLES, operation_count, operation_descriptions
from .paper import PAPER_TABLE4, beside_table4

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
nav button { margin-right: 0.5em; padding: 0.3em 0.8em; } nav button.active { font-weight: 700; }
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


def _fault_count(counts: dict[str, dict[str, int]]) -> int:
    """How many trials ``counts`` (strategy -> task -> trials) holds."""
    return sum(n for v in counts.values() for n in v.values())


def _cell(value: float | None, ci: list[float] | None = None) -> str:
    if value is None:
        return '<td data-value="-1">-</td>'
    interval = f' <span class="ci">[{ci[0]:.2f}, {ci[1]:.2f}]</span>' if ci else ""
    return f'<td data-value="{value:.6f}">{value:.3f}{interval}</td>'


def _board_body(board: dict[str, Any], table_id: str = "tasks") -> str:
    """A per-operation leaderboard's paragraph, task table (``table_id``) and per-task drill-downs."""
    settings = board.get("settings", {})
    tasks = list(settings.get("tasks") or sorted({r["task"] for r in board["operations"]}))
    e = html.escape
    head = "".join(f"<th>{e(TITLES.get(t, t))}</th>" for t in tasks)
    rows = []
    for strategy, rates in board["tasks"].items():
        cis = board.get("tasks_ci95", {}).get(strategy, {})
        cells = "".join(_cell(rates.get(t), cis.get(t)) for t in tasks)
        rows.append(f"<tr><td>{e(strategy)}</td>{cells}</tr>")
    protocol = settings.get("protocol") or {}
    if beside_table4(board):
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
            label = (
                operation_descriptions(t)[k] if t in TASKS and k < operation_count(t) else f"op {k} ({kind})"
            )
            body.append(f'<tr><td data-value="{k}">{e(label)}</td>{cells}</tr>')
        drill.append(
            f"<details><summary>{e(TITLES.get(t, t))}: {len(numbers)} operations</summary>"
            f'<table class="sortable"><thead><tr><th>operation</th>'
            + "".join(f"<th>{e(s)}</th>" for s in strategies)
            + f"</tr></thead><tbody>{''.join(body)}</tbody></table></details>"
        )
    faults = _fault_count(board.get("sim_faults", {}))
    per_op = settings.get("trials", "?")
    bound = settings.get("perturbation", 0.003) * 1000
    name = f"protocol {e(protocol['name'])} ({e(protocol.get('sha', ''))}), " if protocol.get("name") else ""
    anchor = (
        " The paper's rows (italic) come from a different simulator (Isaac Lab): an anchor, not a target."
        if beside_table4(board)
        else ""
    )
    return f"""<p>{board["trials"]} trials ({per_op} per operation and strategy), {name}hidden offset bound {bound:g} mm,
seeds from {settings.get("seed", "?")}; {faults} ended in a simulator fault (counted apart). Success rate per task
with its 95 % Wilson interval; click a column to sort.{anchor}</p>
<table id="{table_id}" class="sortable"><thead><tr><th>strategy</th>{head}</tr></thead>
<tbody>{"".join(rows)}</tbody></table>
<h3>Per operation</h3>
{"".join(drill)}"""


def _assembly_body(board: dict[str, Any], table_id: str) -> str:
    """The assembly track's paragraph and table (:func:`~connector_envs.benchmark.assembly.aggregate_assembly`)."""
    e = html.escape
    settings = board.get("settings", {})
    rows = []
    for r in board["rows"]:
        share = r["completed"] / r["operations"] if r["operations"] else 0.0
        rows.append(
            f"<tr><td>{e(r['strategy'])}</td><td>{e(TITLES.get(r['task'], r['task']))}</td>"
            f"{_cell(r['success'], r['ci95'])}"
            f'<td data-value="{share:.6f}">{r["completed"]:.1f} of {r["operations"]}</td>'
            f'<td data-value="{r["steps"]:.1f}">{r["steps"]:.0f}</td>'
            f'<td data-value="{r["seconds"]:.3f}">{r["seconds"]:.0f}</td>'
            f'<td data-value="{r["trials"]}">{r["trials"]}</td></tr>'
        )
    faults = _fault_count(board.get("sim_faults", {}))
    per_task = settings.get("trials", "?")
    return f"""<p>{board["trials"]} trials ({per_task} per task and strategy): each task's whole assembly as one
episode, every operation in the graph's order with a hidden offset of its own, the parts fastened before
keeping the poses they really reached. A trial succeeds when every operation succeeds; {faults} ended in a
simulator fault (counted apart).</p>
<table id="{table_id}" class="sortable"><thead><tr><th>strategy</th><th>task</th><th>success</th>
<th>operations completed in order</th><th>steps</th><th>simulated s</th><th>trials</th></tr></thead>
<tbody>{"".join(rows)}</tbody></table>"""


def _policies_body(board: dict[str, Any], table_id: str) -> str:
    """The shipped policies' view: a row per policy, its protocol evaluation beside the scripted
    strategies on the same trials (``board["policies"]``, written by ``benchmarks/site.py``)."""
    e = html.escape
    scripted = board.get("scripted", [])
    rows, stale = [], 0
    for r in board["policies"]:
        cells = "".join(_cell(*r["scripted"][s]) if s in r["scripted"] else _cell(None) for s in scripted)
        old = r["sim_version"] < r["current_sim_version"]
        stale += old
        version = f"{r['sim_version']}" + (" (older)" if old else "")
        rows.append(
            f'<tr><td title="{e(r["description"])}">{e(r["policy"])}</td>'
            f"<td>{e(TITLES.get(r['task'], r['task']))} {e(r['operation'])}</td>"
            f'<td data-value="{r["perturbation"]:.6f}">{r["perturbation"] * 1000:g}</td>'
            f'<td data-value="{r["trials"]}">{r["trials"]}</td>{_cell(r["success"], r["ci95"])}{cells}'
            f'<td>{e(version)}</td><td title="{e(r["evaluation"])}" style="text-align:left">'
            f"<small>{e(r['evaluation'].removeprefix('baselines/rl/'))}</small></td></tr>"
        )
    note = (
        f" {stale} of them were evaluated on an older simulation version than this operation type's"
        " current one (marked): their rates are of that simulation, not rerun."
        if stale
        else ""
    )
    head = "".join(f"<th>{e(s)}</th>" for s in scripted)
    return f"""<p>Every shipped policy (<code>policy:NAME</code>), evaluated under the protocol on the
leaderboard's seeds at the hidden offset bound it was trained at, beside the scripted strategies on the same
trials (paired seeds), with 95 % Wilson intervals; hover a policy for what it is.{note}</p>
<table id="{table_id}" class="sortable"><thead><tr><th>policy</th><th>operation</th><th>bound (mm)</th>
<th>trials</th><th>policy</th>{head}<th>simulation version</th><th>records (baselines/rl/)</th></tr></thead>
<tbody>{"".join(rows)}</tbody></table>"""


def _image(plot_png: Path | None, alt: str) -> str:
    if plot_png is None or not plot_png.is_file():
        return ""
    data = base64.b64encode(plot_png.read_bytes()).decode()
    return f'<img alt="{html.escape(alt)}" src="data:image/png;base64,{data}">'


def _document(title: str, body: str, script: str = SCRIPT) -> str:
    e = html.escape
    return f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>{e(title)}</title>
<meta name="viewport" content="width=device-width, initial-scale=1"><style>{STYLE}</style></head>
<body>
<h1>{e(title)}</h1>
{body}
<pre id="selftest"></pre>
<script>{script}</script>
</body></html>
"""


def html_page(
    board: dict[str, Any], plot_png: Path | None = None, title: str = "connector-envs leaderboard"
) -> str:
    """The page for a leaderboard dictionary (:func:`~connector_envs.benchmark.report.aggregate`'s)."""
    image = _image(plot_png, "success per task and strategy")
    return _document(title, _board_body(board) + (f"<h2>Plot</h2>{image}" if image else ""))


#: Switches the site's views: a button per view; ``#NAME`` in the address opens that one.
VIEW_SCRIPT = """
function showView(name) {
  document.querySelectorAll('section.view').forEach(s => { s.hidden = s.dataset.view !== name; });
  document.querySelectorAll('nav button').forEach(b => b.classList.toggle('active', b.dataset.view === name));
}
const views = Array.from(document.querySelectorAll('section.view')).map(s => s.dataset.view);
document.querySelectorAll('nav button').forEach(b => b.addEventListener('click', () => {
  showView(b.dataset.view); history.replaceState(null, '', '#' + b.dataset.view);
}));
const wanted = decodeURIComponent(location.hash.slice(1));
showView(views.includes(wanted) ? wanted : views[0]);
if (location.hash.startsWith('#view-selftest=')) {
  const name = decodeURIComponent(location.hash.slice('#view-selftest='.length));
  showView(name);
  document.getElementById('selftest').textContent = 'shown: ' + Array.from(document.querySelectorAll('section.view'))
    .filter(s => !s.hidden).map(s => s.dataset.view).join(' | ');
}
"""


def html_site(
    views: list[tuple[str, dict[str, Any], Path | None]], title: str = "connector-envs leaderboard"
) -> str:
    """One page holding several leaderboards, switched by a button each (the levels, the assembly track):
    ``views`` are ``(name, board, plot)``, a per-operation board (:func:`~connector_envs.benchmark.report.aggregate`)
    or the assembly track's (``board["track"] == "assembly"``). The first view's task table has the id
    ``tasks`` (the page's ``#selftest`` sorts it); ``#NAME`` opens view NAME.

    Raises:
        ValueError: no view, or two with one name.
    """
    names = [name for name, _, _ in views]
    if not views or len(set(names)) != len(names):
        raise ValueError(f"a site needs views with distinct names, got {names}")
    e = html.escape
    nav = "".join(f'<button data-view="{e(n)}">{e(n)}</button>' for n in names)
    sections = []
    for i, (name, board, plot) in enumerate(views):
        table_id = "tasks" if i == 0 else f"tasks-{i}"
        bodies = {"assembly": _assembly_body, "policies": _policies_body}
        body = bodies.get(board.get("track", ""), _board_body)(board, table_id)
        image = _image(plot, f"{name}: success per task and strategy")
        sections.append(
            f'<section class="view" data-view="{e(name)}"><h2>{e(name)}</h2>{body}{image}</section>'
        )
    return _document(title, f"<nav>{nav}</nav>" + "".join(sections), SCRIPT + VIEW_SCRIPT)
