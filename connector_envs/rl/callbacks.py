"""The training run's SB3 callbacks: its progress bar, the perturbation curriculum, the statistics that go
with the best model and with each evaluation, and the checkpoints (imported only when training: SB3 is the
``rl`` extra)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from stable_baselines3.common.callbacks import BaseCallback, CheckpointCallback, EvalCallback

from ..strategies.policy_files import ObservationStats


class Progress(BaseCallback):
    """A progress bar from ``start`` to ``total`` steps (hidden unless ``show``)."""

    def __init__(self, total: int, start: int = 0, show: bool = True) -> None:
        super().__init__()
        self.total, self.start, self.show = total, start, show

    def _on_training_start(self) -> None:
        from tqdm import tqdm

        self.bar = tqdm(total=self.total, initial=self.start, desc="train", disable=not self.show)

    def _on_step(self) -> bool:
        # on-policy algorithms stop at a rollout boundary, a little past ``total``
        self.bar.update(max(0, min(self.training_env.num_envs, self.total - self.bar.n)))
        return True

    def _on_training_end(self) -> None:
        self.bar.close()


class Curriculum(BaseCallback):
    """Hidden perturbation from ``start`` to ``end`` (m) over the first ``fraction`` of ``total`` steps."""

    def __init__(self, curriculum: dict[str, float], total: int) -> None:
        super().__init__()
        self.curriculum, self.total = curriculum, total

    def _on_step(self) -> bool:
        c = self.curriculum
        f = min(1.0, self.num_timesteps / max(1.0, c["fraction"] * self.total))
        value = c["start"] + f * (c["end"] - c["start"])
        self.training_env.env_method("set_perturbation", value)
        self.logger.record("train/perturbation", value)
        return True


class SaveBestStats(BaseCallback):
    """best_model.zip gets the observation statistics it was evaluated with (best_model_vecnormalize.npz)."""

    def __init__(self, out: Path) -> None:
        super().__init__()
        self.out = out

    def _on_step(self) -> bool:
        vec = self.model.get_vec_normalize_env()
        if vec is not None:
            ObservationStats.of(vec).save(self.out / "best_model_vecnormalize.npz")
        return True


class ShareStats(BaseCallback):
    """The evaluation env normalises observations with the training env's statistics (both VecNormalize)."""

    def __init__(self, env: Any, eval_env: Any) -> None:
        super().__init__()
        self.env, self.eval_env = env, eval_env

    def _on_step(self) -> bool:
        self.eval_env.obs_rms = self.env.obs_rms
        return True


def training_callbacks(
    out: Path,
    total: int,
    curriculum: dict[str, float] | None,
    eval_env: Any,
    eval_freq: int,
    n_eval: int,
    progress: bool,
    start: int = 0,
) -> list[Any]:
    """The run's callbacks, in order: progress, checkpoints, the curriculum (if any), evaluation (with an
    ``eval_env``)."""
    cbs: list[Any] = [
        Progress(total, start, progress),
        # checkpoints/model_N_steps.zip beside model_vecnormalize_N_steps.pkl (SB3 writes pickles; the run
        # converts them to .npz when it ends, and TrainedPolicy reads only .npz)
        CheckpointCallback(
            max(eval_freq, 1000), str(out / "checkpoints"), name_prefix="model", save_vecnormalize=True
        ),
    ]
    if curriculum:
        cbs.append(Curriculum(curriculum, total))
    if eval_env is not None:
        cbs.append(
            EvalCallback(
                eval_env,
                n_eval_episodes=n_eval,
                eval_freq=eval_freq,
                best_model_save_path=str(out),
                log_path=str(out / "eval"),
                deterministic=True,
                callback_on_new_best=SaveBestStats(out),
            )
        )
    return cbs
