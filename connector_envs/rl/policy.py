"""A trained SB3 policy as a leaderboard strategy (``policy:PATH/model.zip``)."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np


class TrainedPolicy:
    """Acts with a saved model (deterministically), normalising observations with the statistics saved
    beside it (``vecnormalize.pkl``) when there are any."""

    def __init__(self, path: str | Path):
        import pickle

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

    def reset(self, obs: np.ndarray, info: Mapping[str, Any]) -> None:
        pass

    def act(self, obs: np.ndarray) -> np.ndarray:
        x = np.asarray(obs, dtype=np.float32)
        if self.rms is not None:
            x = np.clip((x - self.rms.mean) / np.sqrt(self.rms.var + self.eps), -self.clip, self.clip).astype(
                np.float32
            )
        action, _ = self.model.predict(x, deterministic=True)
        return np.asarray(action, dtype=np.float64)
