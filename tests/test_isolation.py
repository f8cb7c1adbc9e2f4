"""Strategies under evaluation run in their own process (the leaderboard's default): a strategy that
finds the env in its process acts as the oracle in-process (the positive control) and finds nothing
isolated; what comes back through the pipe is never unpickled; failures are errors, not crashes."""

from __future__ import annotations

import os
import pickle
from pathlib import Path

import numpy as np
import pytest

from connector_envs.benchmark.records import TrialKey
from connector_envs.benchmark.runner import check_strategy_names, run_trial
from connector_envs.contract import OBS_SIZE
from connector_envs.strategies.isolated import IsolatedStrategy, StrategyError

PEEK = "py:tests.hostile_strategies:PeekingStrategy"


def test_a_peeking_strategy_reaches_the_ground_truth_in_process_and_nothing_isolated():
    keys = [TrialKey("plane", 9, PEEK, seed) for seed in (0, 1)]
    assert all(run_trial(k, isolate=False).success for k in keys)  # positive control: it can cheat here
    assert not any(run_trial(k, isolate=True).success for k in keys)
    assert all(run_trial(TrialKey("plane", 9, "grid", 0), isolate=iso).success for iso in (True, False))


def test_isolated_and_in_process_trials_are_identical():
    key = TrialKey("plane", 1, "hybrid", 4)
    a, b = run_trial(key, isolate=True), run_trial(key, isolate=False)
    assert (a.success, a.steps, a.translation_error, a.rotation_error) == (
        b.success,
        b.steps,
        b.translation_error,
        b.rotation_error,
    )


def test_a_payload_written_into_the_pipe_is_never_unpickled():
    seed = os.getpid()
    marker = f"/tmp/connector_envs_pipe_payload_{seed}"
    if os.path.exists(marker):
        os.unlink(marker)
    strategy = IsolatedStrategy("py:tests.hostile_strategies:PipeWriter", seed)
    strategy.reset(np.zeros(OBS_SIZE, np.float32), {})
    with pytest.raises(StrategyError, match="not an action"):
        strategy.act(np.zeros(OBS_SIZE, np.float32), {})
    assert not os.path.exists(marker)
    from tests.hostile_strategies import Payload

    pickle.loads(pickle.dumps(Payload(marker)))  # positive control: unpickling it would have run it
    assert os.path.exists(marker)
    os.unlink(marker)


def test_a_crashing_strategy_is_an_error_and_the_next_trial_runs():
    strategy = IsolatedStrategy("py:tests.hostile_strategies:Crashing", 0)
    strategy.reset(np.zeros(OBS_SIZE, np.float32), {})
    with pytest.raises(StrategyError, match="ZeroDivisionError: boom"):
        strategy.act(np.zeros(OBS_SIZE, np.float32), {})
    assert run_trial(TrialKey("plane", 9, "grid", 0)).success


def test_strategy_names_are_checked_with_the_valid_ones_listed():
    with pytest.raises(KeyError, match="py:module:Class"):
        check_strategy_names(["py:no_class_here"])
    with pytest.raises(KeyError, match="grid"):
        IsolatedStrategy("nonsense")


def test_every_step_reaches_the_strategy_with_the_info_the_runner_sent():
    # a step whose info is unchanged goes as the observation alone; a changed info must still arrive
    strategy = IsolatedStrategy("py:tests.hostile_strategies:InfoEcho", 0)
    try:
        strategy.reset(np.zeros(OBS_SIZE, np.float32), {"operation_stage": 0})
        for i, stage in enumerate([0, 0, 1, 1, 0, 2, 2]):
            obs = np.full(OBS_SIZE, i, np.float32)
            assert list(strategy.act(obs, {"operation_stage": stage})[:2]) == [i, stage]
    finally:
        strategy.close()


_COUNT_IMPORTS = """
import sys
print("main imported", file=sys.stderr, flush=True)
if __name__ == "__main__":
    import multiprocessing

    import numpy as np

    from connector_envs.contract import OBS_SIZE
    from connector_envs.strategies.isolated import IsolatedStrategy

    if sys.argv[1] == "isolated":
        for seed in range(3):
            strategy = IsolatedStrategy("grid", seed)
            strategy.reset(np.zeros(OBS_SIZE, np.float32), {})
            strategy.act(np.zeros(OBS_SIZE, np.float32), {})
            strategy.server.close()
    else:  # the positive control: a plain fork-server process of this script
        ctx = multiprocessing.get_context("forkserver")
        for _ in range(3):
            p = ctx.Process(target=print, args=("child",))
            p.start()
            p.join()
"""


def test_a_trials_process_does_not_run_the_runners_main_again(tmp_path):
    import subprocess
    import sys

    script = tmp_path / "runner_main.py"
    script.write_text(_COUNT_IMPORTS)

    def imports(mode: str) -> int:
        done = subprocess.run(
            [sys.executable, str(script), mode], capture_output=True, text=True, timeout=300, cwd=Path.cwd()
        )
        assert done.returncode == 0, done.stderr
        return done.stderr.count("main imported")

    assert imports("plain") > 1  # positive control: multiprocessing runs the main in each process
    assert imports("isolated") == 1  # 3 trials' processes, the main run once: by the runner itself


def _strategy_parent_in_a_forked_worker() -> tuple[int, int]:
    from multiprocessing import forkserver

    strategy = IsolatedStrategy("grid", 0)
    try:
        strategy.reset(np.zeros(OBS_SIZE, np.float32), {})
        stat = Path(f"/proc/{strategy.server.process.pid}/stat").read_text()
        return int(stat.rsplit(")", 1)[1].split()[1]), forkserver._forkserver._forkserver_pid or -1
    finally:
        strategy.server.close()


@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="reads /proc")
def test_a_pool_worker_starts_trial_processes_through_its_parents_fork_server():
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor
    from multiprocessing import forkserver

    first = IsolatedStrategy("grid", 0)  # the runner's fork server runs (as after the probe of a run)
    first.server.close()
    server = forkserver._forkserver._forkserver_pid
    assert server is not None
    with ProcessPoolExecutor(1, mp_context=multiprocessing.get_context("fork")) as pool:
        parent, known = pool.submit(_strategy_parent_in_a_forked_worker).result(timeout=120)
    assert parent == server  # forked by the runner's server, not by one the worker started for itself
    assert known == -1  # the worker has no server of its own (one would cost ~0.5 s of CPU a worker)


@pytest.mark.skipif(not Path("/proc/self/limits").exists(), reason="reads /proc")
def test_the_cpu_limit_stays_behind_the_trials_wall_clock_cap():
    import time

    def cpu_limit(timeout: float) -> int:
        strategy = IsolatedStrategy("grid", 0, deadline=time.monotonic() + timeout)
        try:
            limits = Path(f"/proc/{strategy.server.process.pid}/limits").read_text().splitlines()
            return int(next(line for line in limits if line.startswith("Max cpu time")).split()[3])
        finally:
            strategy.server.close()

    assert cpu_limit(60) == 900  # the floor
    assert cpu_limit(2000) == 4000  # a long --trial-timeout is the cap that holds, not the CPU limit


_LOADED = """
import sys
import {module}
heavy = sorted(m for m in ("mujoco", "scipy", "torch", "connector_envs.env") if m in sys.modules)
print(",".join(heavy))
"""


@pytest.mark.parametrize(
    ("module", "heavy"),
    [
        ("connector_envs.strategies.isolated", ""),  # what the fork server of every trial's process preloads
        ("connector_envs.env", "connector_envs.env,mujoco,scipy"),  # positive control: the env loads both
    ],
)
def test_the_trial_processes_server_does_not_load_the_simulator(module, heavy):
    """Each trial's process is forked from a server that imported the isolation module: with MuJoCo and
    SciPy loaded it held 87 MB instead of 39 MB, and forking and ending each trial's process cost ~4 ms more."""
    import subprocess
    import sys

    done = subprocess.run(
        [sys.executable, "-c", _LOADED.format(module=module)], capture_output=True, text=True, timeout=120
    )
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == heavy


def test_the_package_names_load_on_first_use():
    import connector_envs

    assert "Pose" in dir(connector_envs) and connector_envs.Pose.identity().t.tolist() == [0.0, 0.0, 0.0]
    assert connector_envs.align_graph is connector_envs.alignment.align_graph
    with pytest.raises(AttributeError, match="no attribute 'nothing'"):
        connector_envs.nothing  # noqa: B018
