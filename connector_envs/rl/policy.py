"""A trained SB3 policy as a leaderboard strategy (``policy:PATH/model.zip``)."""

from __future__ import annotations

import re
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from .inputs import InputAdapter, PolicyInputs

_CHECKPOINT = re.compile(r"^(?P<prefix>.+)_(?P<steps>\d+)_steps\.zip$")


def normalization_stats_for(model: Path) -> Path | None:
    """The observation statistics saved with ``model``: ``PREFIX_vecnormalize_N_steps.pkl`` beside a
    checkpoint ``PREFIX_N_steps.zip``, ``best_model_vecnormalize.pkl`` beside the evaluation callback's
    ``best_model.zip`` (the statistics it was evaluated with), otherwise the run's final
    ``vecnormalize.pkl``; None when there are none."""
    m = _CHECKPOINT.match(model.name)
    if m:
        stats = model.with_name(f"{m['prefix']}_vecnormalize_{m['steps']}_steps.pkl")
        return stats if stats.exists() else None
    for stats in (model.with_name(f"{model.stem}_vecnormalize.pkl"), model.parent / "vecnormalize.pkl"):
        if stats.exists():
            return stats
    return None


class TrainedPolicy:
    """Acts with a saved model (deterministically), normalising observations with the statistics saved
    beside it (:func:`normalization_stats_for`) when there are any, and seeing the env through the
    :class:`~connector_envs.rl.inputs.PolicyInputs` recorded in the run's ``config.yml`` (time feature,
    residual base strategy seeded with ``seed``). ``path`` may be a run's ``model.zip`` or
    ``best_model.zip`` or one of its ``checkpoints/model_N_steps.zip``."""

    def __init__(self, path: str | Path, seed: int = 0):
        import pickle

        import yaml
        from stable_baselines3 import PPO, SAC

        self.path = Path(path)
        if not self.path.is_file():
            raise FileNotFoundError(f"no trained policy at {self.path}")
        self.name = f"policy:{self.path}"
        for cls in (PPO, SAC):
            try:
                self.model = cls.load(self.path, device="cpu")
                break
            except (ValueError, KeyError, TypeError):
                continue
        else:  # pragma: no cover
            raise ValueError(f"{self.path} is neither a PPO nor a SAC model")
        stats = normalization_stats_for(self.path)
        self.rms = None
        if stats is not None:
            with stats.open("rb") as f:
                venv = pickle.load(f)
            self.rms, self.clip, self.eps = venv.obs_rms, venv.clip_obs, venv.epsilon
        configs = [
            d / "config.yml"
            for d in (self.path.parent, self.path.parent.parent)
            if (d / "config.yml").exists()
        ]
        saved = yaml.safe_load(configs[0].read_text()) if configs else {}
        self.inputs = PolicyInputs.from_dict((saved or {}).get("inputs"))
        self.adapter = InputAdapter(self.inputs, seed)
        self._started = False
        self._first: np.ndarray | None = None

    def reset(self, obs: np.ndarray, info: Mapping[str, Any]) -> None:
        self._first, self._started = self.adapter.reset(obs, info), True

    def act(self, obs: np.ndarray) -> np.ndarray:
        if not self._started:
            raise RuntimeError("call reset(obs, info) before act(obs)")
        # reset() built the input for the first observation (the base strategy acts once per observation)
        x, self._first = (self._first, None) if self._first is not None else (self.adapter.observe(obs), None)
        if self.rms is not None:
            x = np.clip((x - self.rms.mean) / np.sqrt(self.rms.var + self.eps), -self.clip, self.clip).astype(
                np.float32
            )
        action, _ = self.model.predict(x, deterministic=True)
        return self.adapter.action(np.asarray(action, dtype=np.float64))
