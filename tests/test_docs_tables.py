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
    # the claim the docs make from it: no dowel or screw operation leaves p < 0.05 reachable
    assert all(rl_headroom.best_p(f) >= 0.05 for kind in ("dowel", "screw") for *_, f in table[kind])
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
