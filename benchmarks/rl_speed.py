"""Env steps per second of a PPO rollout, and where its time goes (#31 items 1 and 3).

PPO (Stable-Baselines3, the training's own settings: ``MlpPolicy``, observations and rewards normalised
by ``VecNormalize``) collects ``--steps`` env steps on the plane's first dowel (operation 1) with each
number of envs of ``--envs`` (the shipped hyperparameters use 2), once per way of holding the envs:

- ``dummy``: SB3's ``DummyVecEnv`` (every env in the learner's process; ``train --vec dummy`` until now);
- ``fresh``: :class:`~connector_envs.rl.vec.FreshInfoDummyVecEnv` (the same without the deep copy of every
  step's infos);
- ``subproc``: SB3's ``SubprocVecEnv`` (a process per env, a pipe round trip per env and step);
- ``grouped``: :class:`~connector_envs.rl.vec.GroupedSubprocVecEnv` (one process per core, each stepping
  its group of envs per message).

Two episode lengths: ``short`` (the operation's budget cut to 20 steps, so a reset every 20 steps, as a
from-scratch policy's episodes are once it fails fast or succeeds) and ``long`` (the protocol's 400).
Printed: rollout steps/s (the time between a rollout's start and end, resets included, PPO's updates
excluded), steps/s of the whole ``learn`` (updates included), and for the in-process ways the share of
the rollout spent in the simulation (``mj_step``), the connection mechanics and the step's judgement
(reward, info), the observation, the wrappers, the policy's forward pass, the normalisation, and the rest
(SB3's rollout loop: tensors, buffer, callbacks). Each rollout rate is also given as a ratio to the rate
of raw ``mj_step`` calls on Gymnasium's ``humanoid.xml`` (the anchor, measured before and after in the
same run): the machines here are shared. Run from the repository root::

    python benchmarks/rl_speed.py [--steps 8192] [--envs 2 32] [--write docs/benchmarks.md]
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import time
from collections import defaultdict
from collections.abc import Callable
from pathlib import Path
from typing import Any

import mujoco
import torch
from docsection import write_section
from env_speed import anchor_speed
from stable_baselines3 import PPO
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv, VecNormalize

from connector_envs.env import AssemblyEnv
from connector_envs.rl.train import _make_env
from connector_envs.rl.vec import FreshInfoDummyVecEnv, GroupedSubprocVecEnv
from connector_envs.strategies.learned import PolicyInputs

ENV_ID, OPERATION = "Connector/Plane-v0", 1
EPISODES = {"short": 20, "long": 400}
WAYS: dict[str, Callable[[list], Any]] = {
    "dummy": DummyVecEnv,
    "fresh": FreshInfoDummyVecEnv,
    "subproc": lambda fns: SubprocVecEnv(fns, start_method="forkserver"),
    "grouped": lambda fns: GroupedSubprocVecEnv(fns, workers=os.cpu_count() or 2),
}
IN_PROCESS = ("dummy", "fresh")
PARTS = ("simulation", "mechanics and judgement", "observation", "wrappers", "policy", "normalisation")


class Timers:
    """Seconds spent inside each patched callable, by part."""

    def __init__(self) -> None:
        self.seconds: dict[str, float] = defaultdict(float)

    def wrap(self, owner: Any, name: str, part: str) -> None:
        inner = getattr(owner, name)
        seconds = self.seconds

        def timed(*args: Any, **kwargs: Any) -> Any:
            start = time.perf_counter()
            try:
                return inner(*args, **kwargs)
            finally:
                seconds[part] += time.perf_counter() - start

        setattr(owner, name, timed)


class RolloutClock(BaseCallback):
    """The wall time and env steps of the rollouts alone (PPO's updates run between them)."""

    def __init__(self) -> None:
        super().__init__()
        self.seconds, self.steps, self._start, self._at = 0.0, 0, 0.0, 0

    def _on_rollout_start(self) -> None:
        self._start, self._at = time.perf_counter(), self.num_timesteps

    def _on_rollout_end(self) -> None:
        self.seconds += time.perf_counter() - self._start
        self.steps += self.num_timesteps - self._at

    def _on_step(self) -> bool:
        return True


def _instrument(venv: Any, model: PPO, norm: VecNormalize, timers: Timers) -> None:
    """Time each part of an in-process rollout: the env's steps split by method, the policy, the normalisation."""
    for wrapped in venv.envs:
        env = wrapped.unwrapped
        assert isinstance(env, AssemblyEnv)
        timers.wrap(env, "_simulate", "simulation")
        timers.wrap(env, "_after_step", "_after_step")  # less the observation, below
        timers.wrap(env, "_sense", "observation")
        timers.wrap(env, "step", "_env")
        timers.wrap(wrapped, "step", "_wrapped")
    timers.wrap(model.policy, "forward", "policy")
    timers.wrap(norm, "normalize_obs", "normalisation")
    timers.wrap(norm, "normalize_reward", "normalisation")
    timers.wrap(norm.obs_rms, "update", "normalisation")
    timers.wrap(norm.ret_rms, "update", "normalisation")


def _parts(timers: Timers, rollout: float) -> dict[str, float]:
    """Each part's share of the rollout's wall time (the rest is SB3's loop)."""
    s = timers.seconds
    observation_in_step = s["observation"]  # _sense runs inside _after_step (and reset)
    shares = {
        "simulation": s["simulation"],
        "mechanics and judgement": s["_after_step"] - observation_in_step,
        "observation": observation_in_step,
        "wrappers": s["_wrapped"] - s["_env"],
        "policy": s["policy"],
        "normalisation": s["normalisation"],
    }
    shares = {k: v / rollout for k, v in shares.items()}
    shares["rest"] = max(0.0, 1.0 - sum(shares.values()))
    return shares


def measure(way: str, episode: str, steps: int, envs: int, seed: int = 0) -> dict[str, Any]:
    """One PPO ``learn`` of ``steps`` env steps: its rollout and overall rates, and the in-process parts."""
    fns = [
        _make_env(ENV_ID, OPERATION, seed, i, PolicyInputs(), {"insertion_budget": EPISODES[episode]}, 0.99)
        for i in range(envs)
    ]
    venv = WAYS[way](fns)
    norm = VecNormalize(venv, norm_obs=True, norm_reward=True, clip_obs=10.0)
    n_steps = max(16, 1024 // envs)
    model = PPO(
        "MlpPolicy", norm, n_steps=n_steps, batch_size=256, n_epochs=4, seed=seed, device="cpu", verbose=0
    )
    timers = Timers()
    if way in IN_PROCESS:
        _instrument(venv, model, norm, timers)
    clock = RolloutClock()
    start = time.perf_counter()
    model.learn(total_timesteps=steps, callback=clock)
    overall = time.perf_counter() - start
    norm.close()
    result = {
        "way": way,
        "episode": episode,
        "envs": envs,
        "rollout": clock.steps / clock.seconds,
        "overall": model.num_timesteps / overall,
    }
    if way in IN_PROCESS:
        result["parts"] = _parts(timers, clock.seconds)
    return result


def _humanoid_timestep() -> float:
    import gymnasium

    path = Path(gymnasium.__file__).parent / "envs" / "mujoco" / "assets" / "humanoid.xml"
    return float(mujoco.MjModel.from_xml_path(str(path)).opt.timestep)


def report(steps: int, env_counts: list[int]) -> str:
    torch.set_num_threads(1)
    per_call = _humanoid_timestep()
    anchor = anchor_speed() / per_call  # raw mj_step calls per wall second
    rows = []
    for envs in env_counts:
        for episode in EPISODES:
            for way in WAYS:
                r = measure(way, episode, steps, envs)
                print(
                    f"{envs} envs, {episode} {way}: rollout {r['rollout']:.0f} steps/s, overall {r['overall']:.0f}",
                    file=sys.stderr,
                )
                rows.append(r)
    after = anchor_speed() / per_call
    anchor = (anchor + after) / 2
    lines = [
        f"Machine: {platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}, MuJoCo "
        f"{mujoco.__version__}, torch {torch.__version__} (1 thread). Anchor: raw `mj_step` of Gymnasium's "
        f"`humanoid.xml`, {anchor:.0f} calls per wall s. PPO on the plane's op 1, "
        f"{steps} env steps each row; short episodes end after 20 steps, long ones after 400.",
        "",
        "| envs | episodes | envs held | rollout steps/s | ratio to anchor | with updates, steps/s | "
        + " | ".join(PARTS)
        + " | rest |",
        "|---|---|---|---|---|---|" + "---|" * (len(PARTS) + 1),
    ]
    for r in rows:
        parts = r.get("parts")
        shares = (
            [f"{100 * parts[p]:.0f} %" for p in (*PARTS, "rest")]
            if parts
            else ["(other processes)"] + [""] * len(PARTS)
        )
        lines.append(
            f"| {r['envs']} | {r['episode']} | {r['way']} | {r['rollout']:.0f} | {r['rollout'] / anchor:.3f} | "
            f"{r['overall']:.0f} | " + " | ".join(shares) + " |"
        )
    return "\n".join(lines)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=8192, help="env steps per measurement")
    ap.add_argument("--envs", type=int, nargs="+", default=[2, 32], help="numbers of envs to measure with")
    ap.add_argument("--write", type=Path, help="replace the rl-speed section of this file")
    args = ap.parse_args()
    command = f"python benchmarks/rl_speed.py --steps {args.steps} --envs {' '.join(map(str, args.envs))}"
    text = f"Made by `{command}`.\n\n" + report(args.steps, args.envs)
    print(text)
    if args.write:
        write_section(args.write, "rl-speed", text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
