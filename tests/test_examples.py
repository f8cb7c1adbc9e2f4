"""Every script in examples/ runs as a user would run it (small sizes), and prints what it promises."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

EXAMPLES = Path(__file__).parent.parent / "examples"
RUNS = {
    "gymnasium_loop.py": ([], "steps (limit 400), success:"),
    "sb3_training.py": (["--steps", "512", "--episodes", "1"], "PPO after 512 steps: "),
    "pixel_ppo.py": (["--steps", "256", "--episodes", "1"], "pixel PPO after 256 steps: "),
    # public seeds: a sealed run's offsets differ every run, and a blind push succeeds now and then
    "custom_strategy.py": (
        ["--trials", "1", "--public-seeds"],
        "| py:custom_strategy:PushDown/dowel | 0.000 |",
    ),
    "byo_stool.py": (["--out", "{tmp}/stool"], "wrote"),
}


def test_every_example_is_run_here():
    assert sorted(RUNS) == sorted(p.name for p in EXAMPLES.glob("*.py"))


@pytest.mark.parametrize("name", sorted(RUNS))
def test_example_runs(name, tmp_path):
    args, expected = RUNS[name]
    cmd = [sys.executable, str(EXAMPLES / name), *(a.format(tmp=tmp_path) for a in args)]
    if name == "custom_strategy.py":
        cmd += ["--out", str(tmp_path / "board")]
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=600, cwd=tmp_path)
    assert done.returncode == 0, done.stderr[-2000:]
    assert expected in done.stdout, done.stdout[-2000:]
