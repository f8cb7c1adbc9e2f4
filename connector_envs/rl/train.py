"""``connector-envs train``: PPO, SAC or recurrent PPO (an LSTM policy, sb3-contrib) on one operation of a
task, with hyperparameters from YAML, vectorised envs, observation / reward normalisation, a perturbation
curriculum, an asymmetric critic (PPO), checkpoints, an evaluation callback, a progress bar,
``progress.csv`` and a learning-curve PNG."""

from __future__ import annotations

import inspect
import math
import sys
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from ..benchmark.seeds import EVAL_SEED_BASE, FIRST_LEADERBOARD_SEED, SEED_STRIDE
from ..errors import ConnectorEnvsError
from ..protocol import PAPER, Protocol
from ..registry import ENV_IDS
from ..strategies.policy_files import ObservationStats, convert_run, trained_protocol
from .inputs import HYPERPARAMETER_INPUTS, PolicyInputs, PolicyInputWrapper

EXTRA_KEYS = {"n_envs", "normalize", "curriculum", "env_kwargs"} | HYPERPARAMETER_INPUTS
#: AssemblyEnv arguments that ``env_kwargs`` may not set: the operation comes from the command line, and
#: rendering is not for training.
FIXED_ENV_ARGS = {"self", "task", "operation", "render_mode", "width", "height"}
#: The section of an algorithm's hyperparameters applied on top when training a residual policy.
RESIDUAL_SECTION = "residual"
ALGOS = ("ppo", "sac", "recurrent_ppo")
#: Seeds follow :mod:`connector_envs.benchmark.seeds`; at most this many parallel training envs.
MAX_ENVS = 9


class ConfigError(ConnectorEnvsError, ValueError):
    """A bad hyperparameter file or entry; the message lists the valid names."""


def _algo_class(algo: str) -> Any:
    if algo not in ALGOS:
        raise ConfigError(f"unknown algorithm {algo!r}; valid: {', '.join(ALGOS)}")
    if algo == "recurrent_ppo":
        from sb3_contrib import RecurrentPPO

        return RecurrentPPO
    from stable_baselines3 import PPO, SAC

    return {"ppo": PPO, "sac": SAC}[algo]


def load_hyperparams(
    algo: str, env_id: str, path: str | Path | None = None, residual: bool = False
) -> dict[str, Any]:
    """The hyperparameters for ``algo`` on ``env_id``: the file's ``default`` updated by the env's entry
    and, for a residual policy, by the ``residual`` entry.

    Raises:
        ConfigError: unknown algorithm, a key that is neither a constructor argument of the algorithm
            nor one of :data:`EXTRA_KEYS`, or a file that is not a YAML mapping.
    """
    cls = _algo_class(algo)
    name = str(path) if path else "the shipped hyperparams.yml"
    raw = (
        Path(path).read_bytes()
        if path
        else (resources.files("connector_envs.rl") / "hyperparams.yml").read_bytes()
    )
    try:
        data = yaml.safe_load(raw.decode("utf-8"))
    except UnicodeDecodeError as exc:
        raise ConfigError(f"{name} is not UTF-8 text ({exc.reason} at byte {exc.start})") from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""
        problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
        raise ConfigError(f"{name} is not valid YAML{where}: {problem}") from None
    if not isinstance(data, dict) or not isinstance(data.get(algo, {}), dict):
        raise ConfigError("hyperparameters must be a mapping {algo: {env id or default: {key: value}}}")
    section = data.get(algo, {})
    params = {
        **section.get("default", {}),
        **section.get(env_id, {}),
        **(section.get(RESIDUAL_SECTION, {}) if residual else {}),
    }
    valid = (
        set(inspect.signature(cls.__init__).parameters) - {"self", "env", "_init_setup_model"} | EXTRA_KEYS
    )
    owned = sorted(set(params) & TRAINER_KEYS)
    if owned:
        raise ConfigError(
            f"{owned} are set by the trainer (the seed by --seed), not by a hyperparameter file"
        )
    bad = sorted(set(params) - valid)
    if bad:
        raise ConfigError(
            f"unknown {algo} hyperparameters {bad}; valid: {', '.join(sorted(valid - TRAINER_KEYS))}"
        )
    _check_numbers(params)
    required = {
        n
        for n, p in inspect.signature(cls.__init__).parameters.items()
        if p.default is inspect.Parameter.empty and n not in ("self", "env")
    }
    missing = sorted(required - set(params))
    if missing:
        raise ConfigError(f"{algo} hyperparameters must set {missing} (e.g. policy: MlpPolicy)")
    _check_env_kwargs(params.get("env_kwargs"))
    if isinstance(params.get("learning_rate"), dict):
        learning_rate_schedule(params["learning_rate"])  # checked before anything runs
    return params


#: Constructor arguments the trainer sets itself.
TRAINER_KEYS = {"seed", "verbose"}
#: Numeric hyperparameters and the values they may take (any other number must at least be finite).
POSITIVE_INTS = {"n_steps", "batch_size", "n_epochs", "buffer_size", "n_envs"}
NON_NEGATIVE_INTS = {"learning_starts"}
UNIT_INTERVAL = {"gamma", "gae_lambda", "tau"}
POSITIVE = {"learning_rate", "max_grad_norm"}


def _check_numbers(params: dict[str, Any]) -> None:
    """Numbers in range before anything runs (``n_steps: -5`` or ``learning_rate: .nan`` fail late or not
    at all inside SB3)."""
    for key, v in params.items():
        number = isinstance(v, int | float) and not isinstance(v, bool)
        if key in POSITIVE_INTS | NON_NEGATIVE_INTS:
            low = 1 if key in POSITIVE_INTS else 0
            if not (isinstance(v, int) and not isinstance(v, bool) and v >= low):
                raise ConfigError(f"{key} must be a whole number >= {low}, got {v!r}")
        elif number and not math.isfinite(v):
            raise ConfigError(f"{key} must be a finite number, got {v!r}")
        elif key in UNIT_INTERVAL and not (number and 0 < v <= 1):
            raise ConfigError(f"{key} must be a number in (0, 1], got {v!r}")
        elif key in POSITIVE and not isinstance(v, dict) and not (number and v > 0):
            raise ConfigError(f"{key} must be a number > 0, got {v!r}")


def learning_rate_schedule(value: dict[str, Any]) -> Any:
    """``learning_rate: {start: 3.0e-4, end: 3.0e-5}``: linear from ``start`` to ``end`` over the training
    (SB3's ``LinearSchedule``; a plain number is a constant rate).

    Raises:
        ConfigError: other keys, or values that are not positive numbers.
    """
    from stable_baselines3.common.utils import LinearSchedule

    numbers = all(
        isinstance(value.get(k), int | float) and math.isfinite(value[k]) and value[k] > 0
        for k in ("start", "end")
    )
    if set(value) != {"start", "end"} or not numbers:
        raise ConfigError(
            f"learning_rate must be a number > 0 or a mapping {{start: > 0, end: > 0}} (linear), got {value!r}"
        )
    return LinearSchedule(float(value["start"]), float(value["end"]), 1.0)


def _check_env_kwargs(env_kwargs: Any) -> None:
    """``env_kwargs`` must be a mapping of :class:`~connector_envs.env.AssemblyEnv` arguments."""
    from ..env import AssemblyEnv

    if env_kwargs is None:
        return
    valid = set(inspect.signature(AssemblyEnv.__init__).parameters) - FIXED_ENV_ARGS
    if not isinstance(env_kwargs, dict):
        raise ConfigError(f"env_kwargs must be a mapping of env arguments ({', '.join(sorted(valid))})")
    bad = sorted(set(env_kwargs) - valid)
    if bad:
        raise ConfigError(f"unknown env_kwargs {bad}; valid: {', '.join(sorted(valid))}")


def _make_env(
    env_id: str,
    operation: int,
    seed: int,
    rank: int,
    inputs: PolicyInputs,
    env_kwargs: dict[str, Any],
    gamma: float,
) -> Any:
    def make():
        import gymnasium as gym
        from stable_baselines3.common.monitor import Monitor

        env_seed = seed + SEED_STRIDE * rank
        inner = PolicyInputWrapper(
            gym.make(env_id, operation=operation, **env_kwargs), inputs, seed=env_seed, gamma=gamma
        )
        env = Monitor(inner, info_keywords=("is_success",))
        env.reset(seed=env_seed)
        return env

    return make


#: How the training envs are held (:func:`make_vec_env`).
VEC_KINDS = ("dummy", "grouped", "subproc")


def make_vec_env(
    env_id: str,
    operation: int,
    n_envs: int,
    seed: int,
    vec: str = "dummy",
    inputs: PolicyInputs | None = None,
    env_kwargs: dict[str, Any] | None = None,
    gamma: float = 0.99,
) -> Any:
    """``n_envs`` copies of the single-operation env (made with ``env_kwargs``) seen through ``inputs``;
    ``vec`` one of :data:`VEC_KINDS`: "dummy" (every env in this process), "grouped" (one process per core,
    each stepping its group of envs per message: :class:`~connector_envs.rl.vec.GroupedSubprocVecEnv`) or
    "subproc" (SB3's, a process per env); docs/benchmarks.md measures them. All three give the same
    rollouts. ``gamma`` is the training's discount (a scripted screw turn's rewards are discounted by it).

    Raises:
        ValueError: an unknown ``vec`` (the message lists the valid ones).
    """
    from stable_baselines3.common.vec_env import SubprocVecEnv

    from .vec import FreshInfoDummyVecEnv, GroupedSubprocVecEnv

    if vec not in VEC_KINDS:
        raise ValueError(f"unknown vec {vec!r}; valid: {', '.join(VEC_KINDS)}")
    fns = [
        _make_env(env_id, operation, seed, i, inputs or PolicyInputs(), env_kwargs or {}, gamma)
        for i in range(n_envs)
    ]
    if vec == "subproc":
        return SubprocVecEnv(fns)
    if vec == "grouped":
        return GroupedSubprocVecEnv(fns)
    return FreshInfoDummyVecEnv(fns)


def train(
    env_id: str,
    operation: int,
    algo: str = "ppo",
    steps: int = 200_000,
    seed: int = 0,
    out: str | Path = "out/train",
    hyperparams: str | Path | None = None,
    eval_freq: int = 10_000,
    n_eval: int = 10,
    vec: str = "dummy",
    progress: bool = True,
    residual: str | None = None,
    torch_threads: int = 1,
    resume_from: str | Path | None = None,
    protocol: Protocol | None = None,
) -> Path:
    """Train and save ``out/model.zip`` (+ ``vecnormalize.npz``, ``progress.csv``, ``learning_curve.png``,
    ``config.yml`` with the :class:`PolicyInputs` that evaluation rebuilds).

    Args:
        residual: a scripted strategy (``grid``, ``hybrid``, ``random``) whose actions the policy corrects
            (:mod:`connector_envs.strategies.learned`); ``None`` trains the policy on its own.
        torch_threads: torch's threads for this process. 1 by default: the networks are small and the
            envs step in this same process, so more threads only contend for the cores (measured here, two
            runs side by side on 2 cores: 80 -> 500 env steps/s each for PPO, 40 -> 270 for recurrent PPO).
        resume_from: a saved model (``model.zip`` or a checkpoint) of an earlier run of the same env,
            operation, algorithm and policy inputs: training goes on from its weights, optimiser state,
            step count and observation statistics up to ``steps`` in all, into ``out`` (a new run folder:
            the earlier run and its records stay as they are). The reward normalisation's running
            statistics are not saved with a model and start afresh.
        protocol: the protocol to train under (its settings that differ from the paper's go into the env
            arguments, under any the hyperparameters' ``env_kwargs`` set); the one the run ends under is in
            ``config.yml`` (``protocol``).

    Returns:
        The path of the saved model.

    Raises:
        ConfigError: bad settings, or a ``resume_from`` model of another run kind, without its
            statistics, or already trained ``steps`` or more.
    """
    import stable_baselines3  # noqa: F401  (the rl extra: a missing one is reported before any check)

    _check_arguments(env_id, steps, torch_threads)
    run = run_settings(algo, env_id, hyperparams, residual, seed, protocol)
    import torch

    done = (
        0
        if resume_from is None
        else _resume_point(Path(resume_from), env_id, operation, algo, run.inputs, steps)
    )
    torch.set_num_threads(torch_threads)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    env, eval_env = _training_envs(env_id, operation, seed, vec, run)
    model = _build_model(algo, env, seed, run)
    steps = _whole_rollouts(model, algo, run.n_envs, steps, done)
    _set_logger(model, out, run.params)
    if resume_from is not None:
        _load_resumed(model, env if run.normalize else None, Path(resume_from), done)
    from .callbacks import ShareStats, training_callbacks

    callbacks = training_callbacks(
        out, steps, run.curriculum, eval_env, max(eval_freq // run.n_envs, 1), n_eval, progress, start=done
    )
    if run.normalize:
        callbacks.insert(0, ShareStats(env, eval_env))  # evaluate with the training statistics
    # written first, so that checkpoints of a run that is stopped early can be evaluated
    resumed = {"model": str(resume_from), "steps": done} if resume_from is not None else None
    write_run_config(out, env_id, operation, algo, steps, seed, run.used(), run.inputs, resumed)
    model.learn(total_timesteps=steps - done, callback=callbacks, reset_num_timesteps=resume_from is None)
    _save_run(model, env, out, run.normalize)
    env.close()
    eval_env.close()
    return out / "model.zip"


def _check_arguments(env_id: str, steps: Any, torch_threads: Any) -> None:
    if env_id not in ENV_IDS:
        raise ConfigError(f"unknown env {env_id!r}; valid: {', '.join(ENV_IDS)}")
    if isinstance(steps, bool) or not isinstance(steps, int) or steps < 1:
        raise ConfigError(f"steps must be a whole number >= 1, got {steps!r}")
    if isinstance(torch_threads, bool) or not isinstance(torch_threads, int) or torch_threads < 1:
        raise ConfigError(f"torch_threads must be a whole number >= 1, got {torch_threads!r}")


@dataclass
class RunSettings:
    """A run's settings from its hyperparameters: the algorithm's own (``params``, what its constructor
    takes) and the run's (``n_envs``, ``normalize``, ``curriculum``, ``env_kwargs``, the policy inputs)."""

    params: dict[str, Any]
    n_envs: int
    normalize: bool
    curriculum: dict[str, float] | None
    env_kwargs: dict[str, Any]
    inputs: PolicyInputs

    def used(self) -> dict[str, Any]:
        """The hyperparameters as ``config.yml`` records them."""
        return {
            **self.params,
            "n_envs": self.n_envs,
            "normalize": self.normalize,
            "curriculum": self.curriculum,
            **({"env_kwargs": self.env_kwargs} if self.env_kwargs else {}),
        }


def run_settings(
    algo: str,
    env_id: str,
    hyperparams: str | Path | None,
    residual: str | None,
    seed: int,
    protocol: Protocol | None,
) -> RunSettings:
    """The settings of a run of ``algo`` on ``env_id`` (:func:`load_hyperparams`; ``protocol``'s changes of
    the paper's go under the file's ``env_kwargs``), checked.

    Raises:
        ConfigError: an unknown algorithm, a seed or ``n_envs`` out of range, bad policy inputs.
    """
    params = load_hyperparams(algo, env_id, hyperparams, residual=residual is not None)
    _algo_class(algo)
    n_envs = int(params.pop("n_envs", 1))
    # every episode of training and of the evaluation callback comes from seeds the leaderboard never
    # uses: training streams seed + 1000 * rank, the callback's stream EVAL_SEED_BASE + seed
    if not (0 <= seed < SEED_STRIDE and 1 <= n_envs <= MAX_ENVS):
        raise ConfigError(
            f"seed must be in [0, {SEED_STRIDE}) and n_envs in [1, {MAX_ENVS}] (training and evaluation seeds "
            f"stay below the leaderboard's {FIRST_LEADERBOARD_SEED}); got seed={seed}, n_envs={n_envs}"
        )
    normalize = bool(params.pop("normalize", True))
    curriculum = params.pop("curriculum", None)
    env_kwargs = params.pop("env_kwargs", None) or {}
    if protocol is not None:
        env_kwargs = {**protocol.changes(PAPER), **env_kwargs}
    try:
        inputs = PolicyInputs(
            residual=residual, **{k: params.pop(k) for k in HYPERPARAMETER_INPUTS if k in params}
        )
    except (TypeError, ValueError) as e:
        raise ConfigError(str(e)) from None
    if inputs.privileged_critic and (algo != "ppo" or params.get("policy") != "MlpPolicy"):
        raise ConfigError(
            f"privileged_critic needs algo ppo with policy MlpPolicy, got {algo} with {params.get('policy')}"
        )
    return RunSettings(params, n_envs, normalize, curriculum, env_kwargs, inputs)


def _training_envs(env_id: str, operation: int, seed: int, vec: str, run: RunSettings) -> tuple[Any, Any]:
    """The training envs and the evaluation callback's (normalised, the latter's rewards not)."""
    gamma = float(run.params.get("gamma", 0.99))  # SB3's default for every algorithm here
    env = make_vec_env(env_id, operation, run.n_envs, seed, vec, run.inputs, run.env_kwargs, gamma)
    eval_env = make_vec_env(
        env_id, operation, 1, EVAL_SEED_BASE + seed, inputs=run.inputs, env_kwargs=run.env_kwargs, gamma=gamma
    )
    if run.normalize:
        from stable_baselines3.common.vec_env import VecNormalize

        env = VecNormalize(env, norm_obs=True, norm_reward=True, clip_obs=10.0)
        eval_env = VecNormalize(eval_env, norm_obs=True, norm_reward=False, training=False)
    return env, eval_env


def _build_model(algo: str, env: Any, seed: int, run: RunSettings) -> Any:
    """The algorithm's model on ``env``, from the run's parameters (a learning-rate schedule built, the
    asymmetric policy for a privileged critic)."""
    params = run.params
    # constructor arguments that are not the file's values as written
    overrides = (
        {"learning_rate": learning_rate_schedule(params["learning_rate"])}
        if isinstance(params.get("learning_rate"), dict)
        else {}
    )
    if run.inputs.privileged_critic:  # the config keeps "MlpPolicy": evaluation rebuilds the actor alone
        from .privileged import PRIVILEGED_SIZE, asymmetric_policy_class

        actor_inputs = env.observation_space.shape[0] - PRIVILEGED_SIZE
        overrides["policy"] = asymmetric_policy_class()
        overrides["policy_kwargs"] = {**(params.get("policy_kwargs") or {}), "actor_inputs": actor_inputs}
    return _algo_class(algo)(env=env, seed=seed, verbose=0, **{**params, **overrides})


def _whole_rollouts(model: Any, algo: str, n_envs: int, steps: int, done: int) -> int:
    """``steps`` rounded up to whole rollouts past ``done`` (on-policy algorithms learn in whole rollouts),
    with a note when that changes it."""
    rollout = int(getattr(model, "n_steps", 0) or 0) * n_envs
    if rollout and (steps - done) % rollout:
        asked, steps = steps, done + -(-(steps - done) // rollout) * rollout
        print(
            f"note: {algo} learns in whole rollouts of {n_envs} x {model.n_steps} = {rollout} steps: training to "
            f"{steps} steps ({asked} asked); the progress bar, config.yml and the model say {steps}",
            file=sys.stderr,
        )
    return steps


def _set_logger(model: Any, out: Path, params: dict[str, Any]) -> None:
    """progress.csv always; TensorBoard events too when the hyperparameters name a tensorboard_log folder
    (SB3 would set its own logger from it, which the CSV logger replaces: both, then)."""
    from stable_baselines3.common.logger import Logger, make_output_format

    formats = [make_output_format("csv", str(out))]
    if params.get("tensorboard_log"):
        formats.append(make_output_format("tensorboard", str(Path(params["tensorboard_log"]) / out.name)))
    model.set_logger(Logger(str(out), formats))


def _save_run(model: Any, env: Any, out: Path, normalize: bool) -> None:
    """``model.zip``, its observation statistics as ``.npz`` (the checkpoints' too) and the learning curve."""
    model.save(out / "model.zip")
    if normalize:
        ObservationStats.of(env).save(out / "vecnormalize.npz")
    convert_run(out, warn=False)  # the checkpoints' statistics, pickled by SB3 in this process
    plot_learning_curve(out)


def _resume_point(
    source: Path, env_id: str, operation: int, algo: str, inputs: PolicyInputs, steps: int
) -> int:
    """The steps ``source`` has trained, once it is known to be a model of the same kind of run with
    fewer than ``steps`` (checked before any env is built)."""
    import json
    import zipfile

    from ..strategies.policy_files import run_config

    if not source.is_file():
        raise ConfigError(f"no model to resume from at {source}")
    _, config = run_config(source)
    ours = {"env": env_id, "operation": operation, "algo": algo, "inputs": inputs.to_dict()}
    differ = [f"{k}: {config.get(k)!r} there, {v!r} here" for k, v in ours.items() if config.get(k) != v]
    if differ:
        raise ConfigError(
            f"{source} is of another kind of run ({'; '.join(differ)}); resume with its settings"
        )
    with zipfile.ZipFile(source) as z:
        done = int(json.loads(z.read("data"))["num_timesteps"])
    if done >= steps:
        raise ConfigError(f"{source} has trained {done} steps already; --steps is the total, give more")
    return done


def _load_resumed(model: Any, vec_normalize: Any, source: Path, done: int) -> None:
    """``source``'s weights, optimiser state, step count and observation statistics into ``model`` (and
    ``vec_normalize``)."""
    from ..strategies.shipped import normalization_stats_for

    model.set_parameters(str(source))  # tensors only (weights_only): nothing is unpickled
    model.num_timesteps = done
    if vec_normalize is not None:
        found = normalization_stats_for(source)
        if found is None:
            raise ConfigError(f"{source} has no observation statistics beside it")
        stats = ObservationStats.load(found)
        rms = vec_normalize.obs_rms
        rms.mean, rms.var, rms.count = stats.mean.copy(), stats.var.copy(), stats.count


def write_run_config(
    out: Path,
    env_id: str,
    operation: int,
    algo: str,
    steps: int,
    seed: int,
    hyperparams: dict[str, Any],
    inputs: PolicyInputs,
    resumed_from: dict[str, Any] | None = None,
) -> None:
    """``out/config.yml`` (what the run used; evaluation rebuilds the policy inputs from it) and
    ``out/hyperparams.yml``, the same settings as a hyperparameter file: ``train --hyperparams
    out/hyperparams.yml`` with the run's command line reproduces the run whatever the shipped defaults
    have become since."""
    (out / "config.yml").write_text(
        yaml.safe_dump(
            {
                "env": env_id,
                "operation": operation,
                "algo": algo,
                "steps": steps,
                "seed": seed,
                "hyperparams": hyperparams,
                "inputs": inputs.to_dict(),
                # the protocol it ends its training under (its name, hash and settings): what evaluate holds
                # the evaluation's against
                "protocol": trained_protocol({"hyperparams": hyperparams}).record(),
                **({"resumed_from": resumed_from} if resumed_from else {}),
            }
        )
    )
    own = {k: v for k, v in inputs.to_dict().items() if k != "residual"}
    (out / "hyperparams.yml").write_text(
        "# the settings of this run; reproduce it with `connector-envs train --hyperparams` this file\n"
        + yaml.safe_dump({algo: {env_id: {**hyperparams, **own}}})
    )


def plot_learning_curve(out: Path) -> Path | None:
    """``learning_curve.png`` from ``progress.csv`` (episode return and success rate against steps)."""
    import csv

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    path = out / "progress.csv"
    if not path.exists():
        return None
    rows = list(csv.DictReader(path.open()))

    def series(key: str) -> tuple[np.ndarray, np.ndarray]:
        pts = [
            (float(r["time/total_timesteps"]), float(r[key])) for r in rows if r.get(key) not in (None, "")
        ]
        return (
            (np.array([p[0] for p in pts]), np.array([p[1] for p in pts]))
            if pts
            else (np.zeros(0), np.zeros(0))
        )

    fig, ax = plt.subplots(figsize=(6, 3.5))
    for key, label in (("rollout/ep_rew_mean", "training return"), ("eval/mean_reward", "evaluation return")):
        x, y = series(key)
        if len(x):
            ax.plot(x, y, label=label)
    ax.set_xlabel("environment steps")
    ax.set_ylabel("return")
    ax2 = ax.twinx()
    for key, label in (
        ("rollout/success_rate", "training success"),
        ("eval/success_rate", "evaluation success"),
    ):
        x, y = series(key)
        if len(x):
            ax2.plot(x, y, "--", label=label)
    ax2.set_ylim(0, 1)
    ax2.set_ylabel("success rate")
    if ax.get_lines() or ax2.get_lines():  # a run too short to finish an episode has nothing to show
        fig.legend(fontsize=7, loc="lower center", ncol=4, frameon=False)
    fig.tight_layout(rect=(0, 0.07, 1, 1))
    fig.savefig(out / "learning_curve.png", dpi=120)
    plt.close(fig)
    return out / "learning_curve.png"
