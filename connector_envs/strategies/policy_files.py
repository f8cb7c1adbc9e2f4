"""Saved policies read without running their code.

An SB3 ``model.zip`` holds JSON (``data``, with some values cloudpickled under ``":serialized:"``) and
PyTorch state dicts (``policy.pth``); SB3's own ``load`` unpickles both, and a ``vecnormalize.pkl`` is a
pickle: loading either runs whatever code a stranger put in it. Here a policy is rebuilt instead from what
is plain data:

* the algorithm and its ``policy_kwargs`` from the run's ``config.yml`` (YAML, read with ``safe_load``) or
  the zip's JSON (plain values only);
* the observation and action spaces from the readable fields of the zip's JSON (shape, bounds);
* the weights from ``policy.pth`` with ``torch.load(..., weights_only=True)`` (tensors only);
* the observation statistics from ``*_vecnormalize*.npz`` (``numpy.load(..., allow_pickle=False)``).

Legacy ``.pkl`` statistics are converted once, explicitly (:func:`convert_pickled_stats`, behind
``--trust-pickle`` on the command line): that is the only place a pickle is ever opened, and only a file
the user says they trust.
"""

from __future__ import annotations

import io
import itertools
import json
import warnings
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import ConnectorEnvsError
from ..protocol import PAPER, SETTINGS, Protocol, get_protocol

#: What ``--trust-pickle`` means, said wherever it is used.
PICKLE_WARNING = (
    "unpickling {path}: a pickle runs any code its author put in it; convert only files you made or trust"
)


class UnsafePolicyFile(ConnectorEnvsError, RuntimeError):
    """A policy file can only be read by unpickling it (a legacy ``.pkl`` or serialized settings)."""


@dataclass(frozen=True)
class ObservationStats:
    """VecNormalize's observation statistics: ``clip((x - mean) / sqrt(var + epsilon), -clip, clip)``."""

    mean: np.ndarray
    var: np.ndarray
    clip: float
    epsilon: float
    count: float = 0.0  # observations the running statistics have seen

    def head(self, n: int) -> ObservationStats:
        """The statistics of the first ``n`` observation columns (an asymmetric policy's actor inputs)."""
        return ObservationStats(self.mean[:n], self.var[:n], self.clip, self.epsilon, self.count)

    def normalize(self, x: np.ndarray) -> np.ndarray:
        return np.clip((x - self.mean) / np.sqrt(self.var + self.epsilon), -self.clip, self.clip).astype(
            np.float32
        )

    def save(self, path: Path) -> None:
        np.savez(path, mean=self.mean, var=self.var, clip=self.clip, epsilon=self.epsilon, count=self.count)

    @classmethod
    def load(cls, path: Path) -> ObservationStats:
        """Read statistics saved by :meth:`save`.

        Raises:
            ValueError: they are not statistics: mean and variance not finite 1-D arrays of one length, a
                negative variance, or a clip / epsilon that is not a finite positive / non-negative number.
        """
        with np.load(path, allow_pickle=False) as f:
            stats = cls(f["mean"], f["var"], float(f["clip"]), float(f["epsilon"]), float(f["count"]))
        ok = (
            stats.mean.ndim == 1
            and stats.mean.shape == stats.var.shape
            and np.all(np.isfinite(stats.mean))
            and np.all(np.isfinite(stats.var))
            and np.all(stats.var >= 0)
            and np.isfinite(stats.clip)
            and stats.clip > 0
            and np.isfinite(stats.epsilon)
            and stats.epsilon >= 0
        )
        if not ok:
            raise ValueError(
                f"{path}: not observation statistics (non-finite or negative variance, or bad shape)"
            )
        return stats

    @classmethod
    def of(cls, vec_normalize: Any) -> ObservationStats:
        """The statistics of a live VecNormalize (what training saves)."""
        rms = vec_normalize.obs_rms
        return cls(
            np.asarray(rms.mean),
            np.asarray(rms.var),
            float(vec_normalize.clip_obs),
            float(vec_normalize.epsilon),
            float(rms.count),
        )


def convert_pickled_stats(pkl: Path, remove: bool = True, warn: bool = True) -> Path:
    """Convert a VecNormalize pickle into ``.npz`` beside it (and remove the pickle): run only on files you
    trust (it unpickles them, with a warning saying so; ``warn=False`` for files this process just wrote)."""
    import pickle

    if warn:
        warnings.warn(PICKLE_WARNING.format(path=pkl), stacklevel=2)
    with pkl.open("rb") as f:
        venv = pickle.load(f)
    out = pkl.with_suffix(".npz")
    ObservationStats.of(venv).save(out)
    if remove:
        pkl.unlink()
    return out


def convert_run(folder: Path, warn: bool = True) -> list[Path]:
    """Convert every VecNormalize pickle under a run folder (trusted: see :func:`convert_pickled_stats`)."""
    return [convert_pickled_stats(p, warn=warn) for p in sorted(folder.rglob("*vecnormalize*.pkl"))]


def _space(entry: dict[str, Any]):  # -> gymnasium.spaces.Box
    """A Box from the readable fields SB3 writes beside a serialized space."""
    from gymnasium import spaces

    kind = str(entry.get(":type:", ""))
    if "Dict" in kind:  # obs_mode's images: a policy of another benchmark
        raise UnsafePolicyFile(
            "the policy observes a Dict (an obs_mode with images): the leaderboard's strategies see the "
            "state vector only (obs_mode='state'); an image policy is evaluated apart (docs/env.md)"
        )
    if "Box" not in kind:
        raise UnsafePolicyFile(f"only Box spaces can be read without unpickling, got {entry.get(':type:')}")
    shape = tuple(int(n) for n in entry["_shape"])
    bounds = [
        np.array(v.strip("[]").split() if isinstance(v, str) else v, dtype=np.float32).ravel()
        for v in (entry["low"], entry["high"])
    ]
    if any(b.size != int(np.prod(shape)) for b in bounds):
        raise UnsafePolicyFile(f"space bounds do not match its shape {shape}")
    return spaces.Box(bounds[0].reshape(shape), bounds[1].reshape(shape), dtype=np.float32)


def run_folder(model: Path) -> Path | None:
    """The training run a saved model belongs to: the folder holding its ``config.yml`` (the model's own,
    or the one above it for a checkpoint); None without one. Nothing is read."""
    for folder in (model.parent, model.parent.parent):
        if (folder / "config.yml").is_file():
            return folder
    return None


def run_config(model: Path) -> tuple[Path | None, dict[str, Any]]:
    """The training run a saved model belongs to (:func:`run_folder`) and its config (YAML, ``safe_load``);
    (None, {}) without one."""
    import yaml

    folder = run_folder(model)
    if folder is None:
        return None, {}
    return folder, yaml.safe_load((folder / "config.yml").read_text()) or {}


def trained_protocol(config: dict[str, Any]) -> Protocol:
    """The protocol a run ended its training under (``config.yml``): the one it recorded, else (a run made
    before runs recorded it) the paper's with the run's ``env_kwargs`` settings and its curriculum's end as
    the perturbation."""
    if isinstance(config.get("protocol"), dict):
        return get_protocol(config["protocol"])
    hp = config.get("hyperparams") or {}
    settings = {k: v for k, v in (hp.get("env_kwargs") or {}).items() if k in SETTINGS}
    if hp.get("curriculum"):
        settings["perturbation"] = float(hp["curriculum"]["end"])
    return PAPER.with_settings(**settings)


def trained_perturbation(config: dict[str, Any]) -> float:
    """The hidden offset bound (m) a run ended its training at (:func:`trained_protocol`'s)."""
    return trained_protocol(config).perturbation


#: The most a model zip's members may inflate to (bytes): its JSON ``data`` and its weights.
MAX_DATA_BYTES, MAX_WEIGHTS_BYTES = 16 << 20, 512 << 20
#: The most parameters a rebuilt network may have (the shipped ones have ~10^4).
MAX_PARAMETERS = 50_000_000


def _read_model(path: Path) -> tuple[dict[str, Any], dict[str, Any]]:
    """An SB3 zip's JSON ``data`` and its policy state dict (tensors only); members that would inflate past
    :data:`MAX_DATA_BYTES` / :data:`MAX_WEIGHTS_BYTES` are refused before they are read."""
    import torch

    with zipfile.ZipFile(path) as z:
        infos = {i.filename: i for i in z.infolist()}
        if not {"data", "policy.pth"} <= set(infos):
            raise ValueError(f"{path} is not an SB3 model (no data / policy.pth)")
        for name, limit in (("data", MAX_DATA_BYTES), ("policy.pth", MAX_WEIGHTS_BYTES)):
            if infos[name].file_size > limit:
                raise ValueError(
                    f"{path}: {name} inflates to {infos[name].file_size} bytes, more than {limit} (refused)"
                )
        data = json.loads(z.read("data"))
        state = torch.load(io.BytesIO(z.read("policy.pth")), map_location="cpu", weights_only=True)
    if not isinstance(data, dict):
        raise ValueError(f"{path}: its data is not a JSON object")
    return data, state


def check_net_arch(path: Path, net_arch: Any, inputs: int, outputs: int) -> None:
    """Refuse a ``net_arch`` that is not a list (or ``pi``/``vf`` dict) of positive layer widths, or whose
    network would have more than :data:`MAX_PARAMETERS` parameters, before anything is allocated."""
    branches = [net_arch.get("pi", []), net_arch.get("vf", [])] if isinstance(net_arch, dict) else [net_arch]
    total = 0
    for layers in branches:
        if not isinstance(layers, list) or not all(isinstance(n, int) and 0 < n <= 1 << 16 for n in layers):
            raise ValueError(f"{path}: net_arch {str(net_arch)[:80]} is not a list of layer widths (1-65536)")
        widths = [inputs, *layers, outputs]
        total += sum((a + 1) * b for a, b in itertools.pairwise(widths))
    if total > MAX_PARAMETERS:
        raise ValueError(
            f"{path}: net_arch {str(net_arch)[:80]} makes {total} parameters, more than {MAX_PARAMETERS}"
        )


def load_policy(path: Path, algo: str | None = None, policy_kwargs: dict[str, Any] | None = None):
    """The SB3 policy network of ``path`` (a ``model.zip``), rebuilt without unpickling anything.

    ``algo`` (``"ppo"``, ``"sac"`` or ``"recurrent_ppo"``) and ``policy_kwargs`` come from the run's
    ``config.yml`` when there is one; otherwise ``policy_kwargs`` from the zip's JSON when it is plain, and
    the algorithm from the policy class's module name.

    Raises:
        UnsafePolicyFile: something needed is only in pickled form.
        ValueError: the file is not an SB3 model of a known algorithm.
    """
    data, state = _read_model(path)
    if policy_kwargs is None:
        saved = data.get("policy_kwargs", {})
        if not isinstance(saved, dict) or ":serialized:" in saved:
            raise UnsafePolicyFile(
                f"{path}: its policy_kwargs are pickled; give them in the run's config.yml"
            )
        policy_kwargs = saved
    policy_kwargs = dict(policy_kwargs)
    if algo is None:
        module = str(data.get("policy_class", {}).get("__module__", ""))
        algo = (
            "sac"
            if "sac" in module
            else "recurrent_ppo"
            if "recurrent" in module
            else "ppo"
            if "common.policies" in module
            else None
        )
    obs_space, act_space = _space(data["observation_space"]), _space(data["action_space"])
    check_net_arch(
        path,
        policy_kwargs.get("net_arch", [64, 64]),
        int(np.prod(obs_space.shape)),
        int(np.prod(act_space.shape)),
    )
    if algo == "ppo":
        from stable_baselines3.common.policies import ActorCriticPolicy as Policy
    elif algo == "sac":
        from stable_baselines3.sac.policies import SACPolicy as Policy
    elif algo == "recurrent_ppo":
        from sb3_contrib.common.recurrent.policies import RecurrentActorCriticPolicy as Policy
    else:
        raise ValueError(f"{path}: unknown algorithm {algo!r}; valid: ppo, sac, recurrent_ppo")
    policy = Policy(obs_space, act_space, lambda _: 0.0, **policy_kwargs)
    policy.load_state_dict(state)
    policy.set_training_mode(False)
    return policy


class Actor:
    """The actor of an asymmetric PPO policy alone (:mod:`connector_envs.rl.privileged`): the policy MLP and
    its action layer, whose input is the policy input and nothing else; the critic, the only part that saw
    privileged state, is not rebuilt. ``predict`` is the deterministic action, like SB3's."""

    def __init__(self, policy_net: Any, action_net: Any, inputs: int, action_space: Any):
        self.policy_net, self.action_net = policy_net, action_net
        self.inputs, self.action_space = inputs, action_space
        self.observation_shape = (inputs,)

    def predict(
        self, observation: np.ndarray, state: Any = None, episode_start: Any = None, deterministic=True
    ):
        import torch

        x = np.asarray(observation, dtype=np.float32)
        if x.shape != self.observation_shape:
            raise ValueError(f"the actor takes the policy input ({self.inputs} values), got shape {x.shape}")
        if not deterministic:
            raise ValueError("the actor alone acts deterministically (its mean action)")
        with torch.no_grad():
            mean = self.action_net(self.policy_net(torch.as_tensor(x)[None]))[0].numpy()
        return np.clip(mean, self.action_space.low, self.action_space.high), None


def load_actor(path: Path, actor_inputs: int, policy_kwargs: dict[str, Any] | None = None) -> Actor:
    """The actor of an asymmetric PPO model at ``path`` (see :class:`Actor`), rebuilt without unpickling.

    Raises:
        ValueError: the weights do not fit an actor with ``actor_inputs`` inputs and ``policy_kwargs``.
    """
    from stable_baselines3.common.torch_layers import MlpExtractor
    from torch import nn

    data, state = _read_model(path)
    kwargs = dict(policy_kwargs or {})
    arch = kwargs.get("net_arch", [64, 64])
    pi = arch.get("pi", []) if isinstance(arch, dict) else arch
    if "activation_fn" in kwargs:
        raise ValueError(f"{path}: an actor is rebuilt with SB3's default activation (Tanh) only")
    act_space = _space(data["action_space"])
    check_net_arch(path, pi, actor_inputs, int(np.prod(act_space.shape)))
    policy_net = MlpExtractor(actor_inputs, {"pi": pi, "vf": []}, nn.Tanh, "cpu").policy_net
    action_net = nn.Linear(policy_net[-2].out_features if pi else actor_inputs, act_space.shape[0])
    for module, prefix in ((policy_net, "mlp_extractor.policy_net."), (action_net, "action_net.")):
        module.load_state_dict({k.removeprefix(prefix): v for k, v in state.items() if k.startswith(prefix)})
        module.eval()
    return Actor(policy_net, action_net, actor_inputs, act_space)
