"""A trained SB3 policy as a leaderboard strategy (``policy:PATH/model.zip``)."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from .inputs import InputAdapter, PolicyInputs


class TrainedPolicy:
    """Acts with a saved model (deterministically), normalising observations with the statistics saved
    beside it (``vecnormalize.pkl``) when there are any, and seeing the env through the
    :class:`~connector_envs.rl.inputs.PolicyInputs` recorded in ``config.yml`` (time feature, residual
    base strategy seeded with ``seed``)."""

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
        stats = self.path.parent / "vecnormalize.pkl"
        self.rms = None
        if stats.exists():
            with stats.open("rb") as f:
                venv = pickle.load(f)
            self.rms, self.clip, self.eps = venv.obs_rms, venv.clip_obs, venv.epsilon
        config = self.path.parent / "config.yml"
        saved = yaml.safe_load(config.read_text()) if config.exists() else {}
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
