"""The RL tables in docs/rl.md are the output of the scripts named above them, from the committed records
(a table is regenerated, never typed): each section equals what its script writes now."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "benchmarks"))


def _section(name: str) -> str:
    doc = (ROOT / "docs" / "rl.md").read_text()
    return doc.split(f"<!-- begin {name} -->\n", 1)[1].split(f"\n<!-- end {name} -->", 1)[0]


def test_the_headroom_table_is_the_full_protocols():
    import rl_headroom

    table = rl_headroom.headroom()
    assert _section("rl-headroom") == rl_headroom.markdown(table)
    # the claims the docs make from it: no dowel operation leaves p < 0.05 reachable; since screws catch
    # only by contact (simulation version 3) every screw operation does
    assert all(rl_headroom.best_p(f) >= 0.05 for *_, f in table["dowel"])
    assert all(rl_headroom.best_p(f) < 0.05 for *_, f in table["screw"]) and len(table["screw"]) == 13
    assert any(rl_headroom.best_p(f) < 0.05 for *_, f in table["mortise_tenon"])  # the positive control


@pytest.mark.parametrize("failures", [0, 4, 5])
def test_the_smallest_reachable_p_is_the_exact_mcnemar_of_all_discordant_pairs(failures):
    import rl_headroom
    from scipy.stats import binomtest

    expected = binomtest(failures, failures, 0.5).pvalue if failures else 1.0
    assert rl_headroom.best_p(failures) == pytest.approx(expected)


def test_the_results_table_is_the_committed_runs():
    import rl_doc

    rows = [r for r in (rl_doc.row(n) for n in rl_doc.FIXED_RUNS) if r is not None]
    assert rows and _section("rl-fixed-results") == rl_doc.markdown(rows)
    assert _section("rl-more-trials") == rl_doc.more_trials() and "evaluation-500" in rl_doc.more_trials()
    assert _section("rl-pre-fix") == rl_doc.pre_fix() and rl_doc.pre_fix().count("| residual PPO") == 3


def _leaderboard_section(name: str) -> str:
    doc = (ROOT / "docs" / "leaderboard.md").read_text()
    return doc.split(f"<!-- begin {name} -->\n", 1)[1].split(f"\n<!-- end {name} -->", 1)[0]


def test_the_assembly_track_table_is_the_committed_runs(tmp_path):
    import shutil

    import assembly_doc

    copy = tmp_path / "assembly-paper"  # report-only rewrites the folder's tables: on a copy
    shutil.copytree(assembly_doc.OUT, copy)
    text = assembly_doc.table(copy)
    assert _leaderboard_section("assembly-track") == text
    assert "| spiral | Plane |" in text and "simulator fault" in text  # the table, and its fault line


def test_the_levels_tables_are_the_committed_runs(tmp_path, monkeypatch):
    import shutil

    import levels_doc

    folders = {}
    for level, out in levels_doc.FOLDERS.items():  # report-only rewrites the folders' tables: on copies
        if (out / "leaderboard.json").is_file():  # a complete run (a running one has written no table yet)
            folders[level] = tmp_path / "baselines" / out.name
            shutil.copytree(out, folders[level])
    monkeypatch.setattr(levels_doc, "ROOT", tmp_path)
    monkeypatch.setattr(levels_doc, "FOLDERS", folders)
    text = "\n".join(levels_doc.level_section(level, out) for level, out in folders.items())
    assert _leaderboard_section("levels") == text
    assert (
        "#### `paper`" in text and "on 14 of 53 operations" in text
    )  # the paper level separates almost nothing


def test_separation_counts_gaps_and_low_tasks():
    import levels_doc

    board = {
        "tasks": {"grid": {"a": 0.7, "b": 0.9}, "spiral": {"a": 0.75, "b": 0.95}},
        "operations": [
            {"strategy": "grid", "task": "a", "operation": 0, "type": "dowel", "success": 0.5},
            {"strategy": "spiral", "task": "a", "operation": 0, "type": "dowel", "success": 0.9},
            {"strategy": "grid", "task": "b", "operation": 0, "type": "dowel", "success": 0.9},
            {"strategy": "spiral", "task": "b", "operation": 0, "type": "dowel", "success": 0.95},
        ],
    }
    low, gaps = levels_doc.separation(board)
    assert low == ["a"] and [(t, op) for t, op, _, _ in gaps] == [("a", 0)]


def test_the_embodiments_table_is_the_committed_runs(tmp_path, monkeypatch):
    import shutil

    import levels_doc

    copies = {}
    for out in (levels_doc.ARM, levels_doc.FOLDERS["paper"]):  # report-only rewrites tables: on copies
        copies[out] = tmp_path / "baselines" / out.name
        shutil.copytree(out, copies[out])
    monkeypatch.setattr(levels_doc, "ROOT", tmp_path)
    text = levels_doc.embodiment_section(copies[levels_doc.ARM], copies[levels_doc.FOLDERS["paper"]])
    assert _leaderboard_section("embodiments") == text
    assert "| spiral | 0.998 / " in text  # the floating gripper's chair rate beside the arm's
