"""Demonstrations: episodes of a strategy recorded into a Minari dataset, for imitation learning.

    connector-envs collect plane --operation 9 --strategy spiral --episodes 100 --out datasets
    # then, with MINARI_DATASETS_PATH=datasets:
    #   minari.load_dataset("connector-envs/plane-op9-spiral-v0")

The strategy acts as under the leaderboard protocol (through
:class:`~connector_envs.strategies.HideGroundTruth`), and the dataset holds what it saw and did:
observations, actions, rewards, terminations, truncations and the numeric public infos, with the
outcome flags of the env's full info (``is_success`` on the step that ends a successful episode,
``sim_unstable`` on a faulted one). Each
episode's outcome, which a learner may read once the episode is over, is in its Minari episode metadata
(``success``, ``fastened``, ``steps``, ``sim_fault``, the final ``translation_error`` / ``rotation_error``),
the success rate in the dataset's metadata. The hidden offset of each episode is kept apart, in
``ground_truth.jsonl`` beside the dataset (with the outcome again), so that a learner trained on the
dataset cannot read it by accident. Episode ``k``
resets with the trial seed of ``seed + k`` (:func:`~connector_envs.benchmark.seeds.env_seed`); seeds
must lie below the leaderboard's 10 000.

Needs the ``data`` extra (``pip install 'connector-envs[data]'``: minari with its HDF5 backend).
"""

from __future__ import annotations

import json
import os
import warnings
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from tqdm import tqdm

from .benchmark.seeds import FIRST_LEADERBOARD_SEED, env_seed
from .protocol import Protocol, get_protocol
from .registry import TASK_INFO, task_name
from .strategies import Episode, HideGroundTruth
from .strategies.isolated import make_strategy

#: The file of per-episode ground truth beside the dataset.
GROUND_TRUTH = "ground_truth.jsonl"


def dataset_id(task: str, operation: int, strategy: str) -> str:
    """The default Minari id: ``connector-envs/<task>-op<k>-<strategy>-v0``."""
    return f"connector-envs/{task.replace('_', '-')}-op{operation}-{strategy}-v0"


#: The outcome flags of the env's full info a dataset stores beside the public info: what a learner may
#: read of an episode once it is over (a strategy under the protocol never sees them).
OUTCOME_FLAGS = ("is_success", "sim_unstable")


def _numeric(info: dict[str, Any]) -> dict[str, np.ndarray]:
    """The public info Minari can store (numbers; the operation's type and stage are in the metadata)."""
    return {
        k: np.asarray(v) for k, v in info.items() if isinstance(v, int | float) and not isinstance(v, bool)
    }


class _KeepFullInfo(gym.Wrapper):
    """Keeps the env's last full info (the recorder reads the outcome flags from it)."""

    def reset(self, **kwargs: Any):
        obs, self.info = self.env.reset(**kwargs)
        return obs, self.info

    def step(self, action: Any):
        obs, reward, terminated, truncated, self.info = self.env.step(action)
        return obs, reward, terminated, truncated, self.info


def _flags(info: dict[str, Any]) -> dict[str, np.ndarray]:
    return {k: np.asarray(bool(info[k])) for k in OUTCOME_FLAGS}


@contextmanager
def _datasets_path(out: Path) -> Iterator[None]:
    """Minari reads where datasets live from ``MINARI_DATASETS_PATH``: set it to ``out`` for the block
    only, so the caller's own setting is left as it was."""
    before = os.environ.get("MINARI_DATASETS_PATH")
    os.environ["MINARI_DATASETS_PATH"] = str(out.resolve())
    try:
        yield
    finally:
        if before is None:
            del os.environ["MINARI_DATASETS_PATH"]
        else:
            os.environ["MINARI_DATASETS_PATH"] = before


def collect(
    task: str,
    operation: int,
    strategy: str,
    episodes: int,
    out: Path,
    seed: int = 0,
    protocol: Protocol | None = None,
    name: str | None = None,
    progress: bool = True,
) -> Path:
    """Record ``episodes`` episodes of ``strategy`` on one operation, under ``protocol`` (the paper's by
    default), into a Minari dataset under ``out`` (the ``MINARI_DATASETS_PATH`` it is written to); returns
    the dataset's folder. Its ground truth file names the protocol (name and hash) on every line.

    Raises:
        ValueError: a seed range reaching the leaderboard's seeds, an unknown task, fewer than 1 episode,
            or a dataset of that id already in ``out``.
    """
    import minari
    from minari.data_collector import EpisodeBuffer

    task_name(task, env_ids=False, folders=False)  # an UnknownTaskError (a ValueError) lists the valid ones
    if episodes < 1:
        raise ValueError(f"episodes must be at least 1, got {episodes}")
    if seed < 0 or seed + episodes > FIRST_LEADERBOARD_SEED:
        raise ValueError(
            f"seeds {seed}..{seed + episodes - 1} reach the leaderboard's (from {FIRST_LEADERBOARD_SEED}): "
            "collect demonstrations below them"
        )
    name = name or dataset_id(task, operation, strategy)
    out = Path(out)
    with _datasets_path(out):
        taken = name in minari.list_local_datasets()
    if taken:
        raise ValueError(f"{out} already holds a dataset {name!r}; delete it or choose another --name")
    protocol = get_protocol(protocol)
    # as plain settings, so that the dataset's env spec (JSON) recreates the same env
    env = gym.make(TASK_INFO[task].env_id, operation=operation, **protocol.settings())
    full = _KeepFullInfo(env)
    hidden = HideGroundTruth(full)
    buffers, truth, outcomes = [], [], []
    for k in tqdm(range(episodes), desc=f"collect {strategy}", disable=not progress):
        reset_seed = env_seed(task, operation, seed + k)
        # float32 actions, as the dataset's action space stores them: the replay sends the same numbers
        episode = Episode(hidden, make_strategy(strategy, seed + k), seed=reset_seed, action_dtype=np.float32)
        observations, actions, rewards, terminations, truncations = [episode.obs], [], [], [], []
        infos = {key: [value] for key, value in {**_flags(full.info), **_numeric(episode.info)}.items()}
        for step in episode:
            for store, value in (
                (observations, step.obs),
                (actions, step.action),
                (rewards, step.reward),
                (terminations, step.terminated),
                (truncations, step.truncated),
            ):
                store.append(value)
            for key, value in {**_flags(full.info), **_numeric(step.info)}.items():
                infos[key].append(value)
        buffers.append(
            EpisodeBuffer(
                id=k,
                seed=reset_seed,
                observations=observations,
                actions=actions,
                rewards=rewards,
                terminations=terminations,
                truncations=truncations,
                infos=infos,
            )
        )
        outcome = env.unwrapped.outcome()
        outcomes.append(
            {
                "success": bool(outcome.success),
                "fastened": bool(outcome.fastened),
                "steps": len(actions),
                "sim_fault": outcome.sim_fault,
                "translation_error": float(outcome.translation_error),
                "rotation_error": float(outcome.rotation_error),
            }
        )
        truth.append(
            {
                "episode": k,
                "seed": seed + k,
                "reset_seed": reset_seed,
                "hidden_offset": env.unwrapped.ground_truth().hidden_offset.tolist(),
                "success": outcome.success,
                "steps": len(actions),
                "sim_fault": outcome.sim_fault,
                "protocol": protocol.name,
                "protocol_sha": protocol.sha,
            }
        )
    op = env.unwrapped.current_operation
    with _datasets_path(out), warnings.catch_warnings():  # Minari asks for an e-mail and an evaluation env
        warnings.simplefilter("ignore", UserWarning)
        dataset = minari.create_dataset_from_buffers(
            dataset_id=name,
            buffer=buffers,
            env=env.spec,
            algorithm_name=f"connector-envs strategy {strategy}",
            author="connector-envs collect",
            description=(
                f"{episodes} episodes of the {strategy} strategy on {task} operation {operation} "
                f"({op.type}, {op.stage}), protocol {protocol.name} ({protocol.sha}: hidden offset bound "
                f"{protocol.perturbation * 1000:g} mm), seeds from "
                f"{seed}. Ground truth per episode in {GROUND_TRUTH} beside the dataset."
            ),
            data_format="hdf5",
        )
        dataset.storage.update_episode_metadata(outcomes, range(episodes))
        dataset.storage.update_metadata(
            {
                "success_rate": sum(o["success"] for o in outcomes) / episodes,
                "protocol": protocol.name,
                "protocol_sha": protocol.sha,
            }
        )
    env.close()
    folder = Path(dataset.spec.data_path).parent
    (folder / GROUND_TRUTH).write_text("".join(json.dumps(t) + "\n" for t in truth))
    return folder
