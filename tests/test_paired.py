"""The paired comparison (exact McNemar on the trials two strategies share) and `evaluate --compare`."""

from __future__ import annotations

import pytest
from scipy.stats import binomtest

from connector_envs.benchmark import TrialRecord
from connector_envs.benchmark.paired import paired_comparison, paired_markdown


def rec(strategy: str, seed: int, success: bool, fault: str = "", op: int = 0) -> TrialRecord:
    return TrialRecord(
        task="plane",
        operation=op,
        operation_type="dowel",
        strategy=strategy,
        seed=seed,
        success=success,
        fastened=success,
        translation_error=0.0,
        rotation_error=0.0,
        steps=10,
        wall_time=0.1,
        perturbation=0.003,
        sim_fault=fault,
    )


def test_discordant_pairs_decide_and_the_p_value_is_the_exact_binomial():
    # 12 seeds: both solve 0-3, only A 4-10 (7), only B 11 (1); B also ran seeds A did not
    a = [rec("a", s, s <= 10) for s in range(12)]
    b = [rec("b", s, s <= 3 or s == 11) for s in range(12)] + [rec("b", s, True) for s in range(12, 20)]
    c = paired_comparison(a + b, "a", "b")
    assert (c.pairs, c.a_successes, c.b_successes, c.only_a, c.only_b) == (12, 11, 5, 7, 1)
    assert c.p_value == pytest.approx(binomtest(7, 8, 0.5).pvalue)  # 0.0703
    # independent rates would have said little: the same counts unpaired differ less clearly
    assert paired_comparison(a + b, "b", "a").p_value == pytest.approx(c.p_value)
    assert "| a | b | 12 | 11 | 5 | 7 | 1 | 0.0703 |" in paired_markdown([c])
    labelled = paired_markdown([c], labels=["Plane"]).splitlines()
    assert labelled[0].startswith("| task | A |") and labelled[1].startswith("|---|---|")
    assert labelled[2] == "| Plane | a | b | 12 | 11 | 5 | 7 | 1 | 0.0703 |"
    with pytest.raises(ValueError, match="2 labels for 1"):
        paired_markdown([c], labels=["Plane", "Chair"])


def test_identical_outcomes_have_p_one_and_faults_leave_the_pairing():
    a = [rec("a", s, s % 2 == 0) for s in range(6)]
    b = [rec("b", s, s % 2 == 0) for s in range(6)]
    assert paired_comparison(a + b, "a", "b").p_value == 1.0
    faulted = [*a[:-1], rec("a", 5, True, fault="contact deeper than 1 mm")]
    c = paired_comparison(faulted + b, "a", "b")
    assert c.pairs == 5 and c.only_a == 0  # the faulted trial is neither side's success


def test_bad_comparisons_are_clear():
    a = [rec("a", s, True) for s in range(3)]
    with pytest.raises(ValueError, match="share no trial"):
        paired_comparison(a + [rec("b", s, True, op=1) for s in range(3)], "a", "b")
    with pytest.raises(ValueError, match="twice"):
        paired_comparison(a, "a", "a")


def test_a_run_is_held_against_a_reference_rate_by_rate_and_in_order():
    from connector_envs.benchmark.report import ranking, reference_markdown

    board = {
        "tasks": {"grid": {"plane": 0.90}, "random": {"plane": 0.10}, "hybrid": {"plane": 0.95}},
        "tasks_ci95": {
            "grid": {"plane": [0.8, 0.96]},
            "random": {"plane": [0.05, 0.2]},
            "hybrid": {"plane": [0.9, 0.98]},
        },
    }
    ref = {"tasks": {"grid": {"plane": 0.70}, "random": {"plane": 0.12}, "hybrid": {"plane": 0.97}}}
    text = reference_markdown(board, ref, "full")
    assert "| grid | Plane | 0.900 [0.80, 0.96] | 0.700 | +0.200 | **no** |" in text
    assert "| random | Plane | 0.100 [0.05, 0.20] | 0.120 | -0.020 | yes |" in text
    assert "| Plane | random < grid < hybrid | random < grid < hybrid |" in text
    assert ranking({"a": 0.5, "b": 0.5, "c": 0.1}) == "c < a = b"


def test_the_leaderboard_command_holds_a_run_against_a_reference(tmp_path, capsys):
    from connector_envs.benchmark import run_leaderboard
    from connector_envs.cli import main

    kw = {"tasks": ["lego_figure"], "strategies": ["grid", "random"], "trials": 1, "operations": [4]}
    run_leaderboard(tmp_path / "a", progress=False, **kw)
    assert (
        main(
            ["leaderboard", "--report-only", "--out", str(tmp_path / "a"), "--reference", str(tmp_path / "a")]
        )
        == 0
    )
    text = (tmp_path / "a" / "against_reference.md").read_text()
    assert "the same hidden offsets" in text and "| grid | LEGO Figure |" in text and "+0.000 | yes |" in text
    assert "| LEGO Figure |" in capsys.readouterr().out
    missing = [
        "leaderboard",
        "--report-only",
        "--out",
        str(tmp_path / "a"),
        "--reference",
        str(tmp_path / "none"),
    ]
    assert main(missing) == 2
    assert "no leaderboard.json" in capsys.readouterr().err
