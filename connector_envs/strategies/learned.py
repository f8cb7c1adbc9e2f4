"""Learned policies as strategies: what a policy sees and how its action reaches the env (the same for
training and evaluation), and a saved SB3 model that acts through it (``policy:PATH/model.zip`` on the
leaderboard). Training lives in :mod:`connector_envs.rl`; SB3 is imported only when a model is loaded.

Two optional additions to the env's 23-d observation:

* a **time feature** (the fraction of the operation's step budget used): a memoryless MLP policy cannot
  search without knowing how long it has been searching; with it, a deterministic policy can follow a
  time-parameterised search pattern (Pardo et al., "Time Limits in Reinforcement Learning", 2018).
* a **residual base**: a scripted strategy (``grid``, ``hybrid``, ``spiral`` or ``random``) runs beside the policy, its
  action is appended to the observation, and the policy's action is a correction added to it,
  ``clip(base + residual_scale * policy, -1, 1)`` (residual RL: Johannink et al. 2019, Silver et al.
  2018). With a zero policy output the result is exactly the base strategy. With
  ``residual_until_inserted`` the correction stops counting once the base strategy has detected that the
  part went in (or a screw has engaged): the base then seats the part and turns the screw unchanged, so a
  correction learned for the search cannot push a part that is already seating off its tolerance.

and one hand-over: with ``turn_engaged_screw`` the policy searches and inserts, and once the held screw's
thread has caught (the observation's flag) the action is the scripted turn every scripted strategy uses
(:func:`~connector_envs.strategies.base.screw_turn`: clockwise at full yaw, descending at the screw's pitch),
as an industrial screwdriver spins once the screw is on its hole. The policy's output is ignored from then
on, so a policy without a scripted base can be trained on translation alone for a screw operation.

and one workspace limit: with ``search_box`` = k > 0 the lateral action is clipped so that the held
attachment's believed position stays within k times the perturbation bound (public, as the scripted
searches use it) of its target on each axis (up to ~0.6 mm more: the flange overshoots its servo
target). The hole is within the bound of where it is believed to be, and a policy exploring from
scratch otherwise wanders centimetres off and learns to slide past a part's edge, where the env's
distance reward is higher (measured on shoe shelf operation 4 at a 5 mm bound: 35-45 mm off, 0 successes
in 100 k steps).

and one restriction of the action: ``controlled_axes``, the action components (0-2 translation x, y, z,
3-4 roll, pitch, 5 yaw) the policy sets; the others are 0 (the base strategy's, for a residual policy).
Exploring all six hurts: yaw noise of a few hundredths of a radian per step adds up over an episode past
the 0.05 rad success tolerance and jams square tenons (measured on plane operation 8: a residual PPO exploring every axis
succeeded in none of its first 37 training episodes; the grid search with translation noise of the same
size, 0.1 action per step, in 5 of 12, without noise in 6 of 12).

The base strategy sees what every strategy sees: the observation and :data:`PUBLIC_INFO`.
:class:`PolicyInputs` is saved in a trained policy's ``config.yml`` so that
:class:`TrainedPolicy` rebuilds the same inputs at evaluation.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import asdict, dataclass
from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np

from ..contract import MAX_TRANSLATION, OBS, OBS_SIZE, public, screw_engaged
from .base import screw_pitch, screw_turn
from .names import policy_name
from .policy_files import ObservationStats, UnsafePolicyFile, load_actor, load_policy, run_config
from .search import STRATEGIES
from .shipped import normalization_stats_for, resolve_policy, stats_file_names


@dataclass(frozen=True)
class PolicyInputs:
    """How observations are extended and actions composed (see the module docstring)."""

    time_feature: bool = False
    residual: str | None = None
    residual_scale: float = 0.5
    controlled_axes: tuple[int, ...] = (0, 1, 2, 3, 4, 5)
    residual_until_inserted: bool = False
    turn_engaged_screw: bool = False
    search_box: float = 0.0
    #: training only: the critic also sees ground truth (:mod:`connector_envs.rl.privileged`); the actor,
    #: the only part that is saved for evaluation, never does
    privileged_critic: bool = False

    def __post_init__(self) -> None:
        # values from YAML arrive as plain scalars and lists
        object.__setattr__(self, "time_feature", bool(self.time_feature))
        object.__setattr__(self, "privileged_critic", bool(self.privileged_critic))
        object.__setattr__(self, "residual_until_inserted", bool(self.residual_until_inserted))
        object.__setattr__(self, "turn_engaged_screw", bool(self.turn_engaged_screw))
        object.__setattr__(self, "search_box", float(self.search_box))
        if not (np.isfinite(self.search_box) and self.search_box >= 0):
            raise ValueError(f"search_box must be a finite number >= 0 (0: off), got {self.search_box!r}")
        object.__setattr__(self, "residual_scale", float(self.residual_scale))
        axes = tuple(int(a) for a in self.controlled_axes)
        if not axes or len(set(axes)) != len(axes) or not all(0 <= a < 6 for a in axes):
            raise ValueError(
                f"controlled_axes must be distinct action indices in 0-5, got {self.controlled_axes!r}"
            )
        object.__setattr__(self, "controlled_axes", axes)
        if self.residual is not None and self.residual not in STRATEGIES:
            raise ValueError(f"unknown residual base {self.residual!r}; valid: {', '.join(STRATEGIES)}")
        if not (np.isfinite(self.residual_scale) and self.residual_scale > 0):
            raise ValueError(f"residual_scale must be a finite number > 0, got {self.residual_scale!r}")

    @property
    def extra(self) -> int:
        """How many values are appended to the env's observation for the policy (the actor)."""
        return int(self.time_feature) + (6 if self.residual else 0)

    def to_dict(self) -> dict[str, Any]:
        return {**asdict(self), "controlled_axes": list(self.controlled_axes)}

    @classmethod
    def from_dict(cls, data: Mapping[str, Any] | None) -> PolicyInputs:
        return cls(**(data or {}))


class InputAdapter:
    """Per-episode state of :class:`PolicyInputs`: call :meth:`reset`, then per step :meth:`observe` on the
    env's observation and :meth:`action` on the policy's output."""

    def __init__(self, inputs: PolicyInputs, seed: int = 0):
        self.inputs = inputs
        self.seed = seed
        self.episodes = 0
        self.base: Any = None
        self.base_action = np.zeros(6)
        self.last_obs = np.zeros(OBS_SIZE)
        self.info: dict[str, Any] = {}
        self.t = 0
        self.budget = 1

    def reset(self, obs: np.ndarray, info: Mapping[str, Any]) -> np.ndarray:
        """Start an episode (``info`` is cut to the public keys) and return the policy's first input."""
        info = self.info = public(info)
        self.t, self.budget = 0, max(1, int(info.get("step_budget", 1)))
        if self.inputs.residual:
            self.base = STRATEGIES[self.inputs.residual](seed=self.seed + self.episodes)
            self.base.reset(obs, info)
        self.episodes += 1
        return self.observe(obs)

    def observe(self, obs: np.ndarray) -> np.ndarray:
        self.last_obs = np.asarray(obs)
        parts = [np.asarray(obs, dtype=np.float32)]
        if self.inputs.time_feature:
            parts.append(np.array([min(1.0, self.t / self.budget)], dtype=np.float32))
        if self.inputs.residual:
            self.base_action = np.asarray(self.base.act(obs, self.info), dtype=np.float64)
            parts.append(self.base_action.astype(np.float32))
        return np.concatenate(parts)

    def action(self, policy_action: np.ndarray) -> np.ndarray:
        """The env action for the policy's output on the controlled axes (for a residual policy: the
        base's action plus the scaled correction)."""
        self.t += 1
        if self.handing_over:
            return screw_turn(screw_pitch(self.info))
        a = np.zeros(6)
        a[list(self.inputs.controlled_axes)] = np.clip(np.asarray(policy_action, dtype=np.float64), -1.0, 1.0)
        if self.inputs.residual:
            if self.inputs.residual_until_inserted and self.base_is_seating:
                return self.base_action.copy()
            a = np.clip(self.base_action + self.inputs.residual_scale * a, -1.0, 1.0)
        if self.inputs.search_box:
            a[:2] = self._inside_box(a[:2])
        if self.inputs.residual:
            self.base.executed(a)  # the base follows the servo target the env really gets
        return a

    def _inside_box(self, lateral: np.ndarray) -> np.ndarray:
        """The lateral action clipped so the believed position stays within the search box."""
        half = self.inputs.search_box * float(self.info.get("perturbation", 0.0) or 0.0)
        xy = np.asarray(self.last_obs[OBS.believed_error][:2], dtype=np.float64)
        return np.clip(lateral, (-half - xy) / MAX_TRANSLATION, (half - xy) / MAX_TRANSLATION).clip(-1.0, 1.0)

    @property
    def handing_over(self) -> bool:
        """``turn_engaged_screw`` and the held screw has engaged: the scripted turn acts, not the policy."""
        return self.inputs.turn_engaged_screw and screw_engaged(self.last_obs)

    @property
    def base_is_seating(self) -> bool:
        """The base strategy has detected that the held part went in, or its screw has engaged."""
        return bool(self.base is not None and (self.base.inserted or screw_engaged(self.last_obs)))


@lru_cache(maxsize=8)
def _network(
    model: Path, stats: Path | None, model_mtime_ns: int, stats_mtime_ns: int
) -> tuple[Any, ObservationStats | None]:
    """A saved model's network and observation statistics, read once per file version and process (a
    leaderboard makes a policy per trial; the network is stateless, a recurrent one's memory is kept by
    the :class:`TrainedPolicy`)."""
    _, saved = run_config(model)
    hyper = saved.get("hyperparams") or {}
    inputs = PolicyInputs.from_dict(saved.get("inputs"))
    normalization = ObservationStats.load(stats) if stats is not None else None
    if inputs.privileged_critic:
        # the actor alone, on the policy input: the critic's privileged columns are not rebuilt
        n = OBS_SIZE + inputs.extra
        actor = load_actor(model, n, hyper.get("policy_kwargs"))
        return actor, normalization.head(n) if normalization is not None else None
    return load_policy(model, saved.get("algo"), hyper.get("policy_kwargs")), normalization


class TrainedPolicy:
    """Acts with a saved model (deterministically), normalising observations with the statistics saved
    beside it (:func:`normalization_stats_for`) when there are any, and seeing the env through the
    :class:`PolicyInputs` recorded in the run's ``config.yml`` (time feature,
    residual base strategy seeded with ``seed``). ``path`` may be a run's ``model.zip`` or
    ``best_model.zip`` or one of its ``checkpoints/model_N_steps.zip``, or a shipped policy's name
    (:mod:`.shipped`).

    Nothing is unpickled (:mod:`.policy_files`): the network is rebuilt from plain data and its weights
    read as tensors only.

    Raises:
        FileNotFoundError: no file at ``path`` and no shipped policy of that name, or a model trained on
            normalised observations whose statistics are not beside it.
        UnsafePolicyFile: the statistics are a legacy pickle (convert them: ``connector-envs
            convert-policy RUN_DIR --trust-pickle``, for files you trust).
    """

    privileged = False

    def __init__(self, path: str | Path, seed: int = 0):
        self.path = resolve_policy(path)
        self.name = policy_name(path)
        _, saved = run_config(self.path)
        stats = normalization_stats_for(self.path)
        if stats is None and (saved.get("hyperparams") or {}).get("normalize"):
            # the network was trained on normalised inputs: without its statistics it acts, wrongly
            raise FileNotFoundError(
                f"{self.path} was trained with normalised observations and its statistics are missing "
                f"(looked for {stats_file_names(self.path)} beside it)"
            )
        if stats is not None and stats.suffix == ".pkl":
            raise UnsafePolicyFile(
                f"{stats} is a pickle, which runs code when loaded; if you trust it, convert it once with "
                f"`connector-envs convert-policy {stats.parent} --trust-pickle` (writes .npz)"
            )
        self.inputs = PolicyInputs.from_dict(saved.get("inputs"))
        self.policy, self.stats = _network(
            self.path.resolve(),
            stats.resolve() if stats is not None else None,
            self.path.stat().st_mtime_ns,
            stats.stat().st_mtime_ns if stats is not None else 0,
        )
        self.adapter = InputAdapter(self.inputs, seed)
        #: the env's values the network takes (its input less the adapter's): OBS_SIZE for a policy trained
        #: on the contract's fields, which then reads an arm's longer observation through the contract view
        self.env_inputs = _input_size(self.policy) - self.inputs.extra
        self._started = False
        self._first: np.ndarray | None = None
        self._memory: Any = None  # a recurrent policy's LSTM state (None for the others)
        self._episode_start = True

    def reset(self, obs: np.ndarray, info: Mapping[str, Any]) -> None:
        self._first, self._started = self.adapter.reset(self.view(obs), info), True
        self._memory, self._episode_start = None, True

    def view(self, obs: np.ndarray) -> np.ndarray:
        """What the network sees of ``obs``: all of it, or for a policy trained on the contract's
        :data:`~connector_envs.contract.OBS_SIZE` fields and an observation that goes on after them (the
        arm's joint fields, ``env.observation_structure``), the contract's fields alone (the contract view:
        they come first, in the same order, on every embodiment). Any other size is refused by the network."""
        obs = np.asarray(obs)
        if obs.ndim == 1 and obs.shape[0] > self.env_inputs == OBS_SIZE:
            return obs[:OBS_SIZE]
        return obs

    def act(self, obs: np.ndarray, info: Mapping[str, Any] | None = None) -> np.ndarray:
        if not self._started:
            raise RuntimeError("call reset(obs, info) before act(obs)")
        # reset() built the input for the first observation (the base strategy acts once per observation)
        x, self._first = (
            (self._first, None) if self._first is not None else (self.adapter.observe(self.view(obs)), None)
        )
        if self.stats is not None:
            x = self.stats.normalize(x)
        action, self._memory = self.policy.predict(
            x, state=self._memory, episode_start=np.array([self._episode_start]), deterministic=True
        )
        self._episode_start = False
        return self.adapter.action(np.asarray(action, dtype=np.float64))


def _input_size(policy: Any) -> int:
    """How many values a loaded network takes (an SB3 policy's observation space, or the actor's input)."""
    space = getattr(policy, "observation_space", None)
    return int(np.prod(space.shape)) if space is not None else int(policy.inputs)
