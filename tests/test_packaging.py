"""An installed wheel finds the shipped graphs, assets and policies (not only a checkout does)."""

from __future__ import annotations

import os
import subprocess
import sys
import zipfile
from pathlib import Path

ROOT = Path(__file__).parent.parent


def test_wheel_carries_graphs_and_assets(tmp_path):
    subprocess.run(
        [sys.executable, "-m", "pip", "wheel", str(ROOT), "--no-deps", "-q", "-w", str(tmp_path / "wheel")],
        check=True,
        capture_output=True,
    )
    wheel = next((tmp_path / "wheel").glob("connector_envs-*.whl"))
    target = tmp_path / "site"
    subprocess.run(
        [sys.executable, "-m", "pip", "install", "--no-deps", "-q", "--target", str(target), str(wheel)],
        check=True,
        capture_output=True,
    )
    code = (
        "import connector_envs, sys; from connector_envs.task import load_task, TASKS\n"
        "assert 'site' in connector_envs.__file__, connector_envs.__file__\n"
        "for n in TASKS:\n"
        "    t = load_task(n); assert t.parts and all(p.visual.is_file() for p in t.parts.values())\n"
        "import connector_envs.strategies, connector_envs.benchmark, connector_envs.tasks.chair\n"
        "from connector_envs.extraction.pipeline import template; assert 'JSON' in template(1)\n"
        "from importlib import resources; import connector_envs.rl.inputs\n"
        "assert 'ppo:' in (resources.files('connector_envs.rl') / 'hyperparams.yml').read_text()\n"
        "from connector_envs.cli import main\n"
        "assert main(['graph', 'validate', 'chair']) == 0  # shipped graphs by name, from the wheel\n"
        "assert main(['build-assets', '--tasks', 'chair']) == 2  # never rebuilt inside site-packages\n"
        "from connector_envs.strategies.shipped import resolve_policy, shipped_policies\n"
        "assert 'site' in str(resolve_policy('plane-op9')) and len(shipped_policies()) >= 3  # by name\n"
        "print(len(load_task('chair').graph.operations()))\n"
    )
    env = {**os.environ, "PYTHONPATH": str(target)}
    out = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, env=env, capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip().splitlines()[-1] == "22" and "--out DIR" in out.stderr
    with zipfile.ZipFile(wheel) as archive:  # the package index shows what it is about
        meta = archive.read(next(n for n in archive.namelist() if n.endswith("dist-info/METADATA"))).decode()
    assert "Classifier: Topic :: Scientific/Engineering" in meta and "Keywords: robotics" in meta
