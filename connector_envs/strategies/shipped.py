"""Trained policies shipped with the package, reachable by name from an installed wheel: ``policy:NAME``
on the leaderboard, ``--policy NAME`` in ``connector-envs evaluate`` (``connector-envs policies`` lists
them). A reference that is a path to a saved model is taken as that path.

Each lives in ``policies/NAME/`` (the repository root in a checkout, ``connector_envs.data.policies`` in
the wheel): ``model.zip`` holding only what :class:`~connector_envs.strategies.learned.TrainedPolicy`
reads (SB3's ``data`` and ``policy.pth``; no optimizer state), its observation statistics
``vecnormalize.npz``, the training run's ``config.yml`` and ``card.yml`` (where it came from: the run's
model and that file's sha256). :func:`package_policy` makes such a folder from a training run;
:func:`normalization_stats_for` finds the observation statistics saved beside any model.
"""

from __future__ import annotations

import hashlib
import re
import shutil
import zipfile
from pathlib import Path
from typing import Any

import yaml

from ..resources import policies_dir
from .policy_files import run_config, trained_perturbation

#: A shipped policy's name: lower-case letters, digits and dashes (``plane-op9``).
NAME = re.compile(r"^[a-z0-9][a-z0-9-]*$")
#: The members of an SB3 zip that loading a policy needs (the rest is optimizer state and system info).
KEPT_MEMBERS = ("data", "policy.pth", "_stable_baselines3_version")


#: A checkpoint's file name (``PREFIX_N_steps.zip``), whose statistics are ``PREFIX_vecnormalize_N_steps``.
_CHECKPOINT = re.compile(r"^(?P<prefix>.+)_(?P<steps>\d+)_steps\.zip$")


def _stats_candidates(model: Path) -> list[Path]:
    m = _CHECKPOINT.match(model.name)
    if m:
        return [model.with_name(f"{m['prefix']}_vecnormalize_{m['steps']}_steps")]
    return [model.with_name(f"{model.stem}_vecnormalize"), model.parent / "vecnormalize"]


def stats_file_names(model: Path) -> str:
    """The ``.npz`` names :func:`normalization_stats_for` looks for beside ``model`` (for error messages)."""
    return " or ".join(f"{stem.name}.npz" for stem in _stats_candidates(model))


def normalization_stats_for(model: Path) -> Path | None:
    """The observation statistics saved with ``model``: ``PREFIX_vecnormalize_N_steps.npz`` beside a
    checkpoint ``PREFIX_N_steps.zip``, ``best_model_vecnormalize.npz`` beside the evaluation callback's
    ``best_model.zip`` (the statistics it was evaluated with), otherwise the run's final
    ``vecnormalize.npz``; a legacy ``.pkl`` where no ``.npz`` is; None when there are none."""
    for stem in _stats_candidates(model):
        for suffix in (".npz", ".pkl"):
            if stem.with_suffix(suffix).exists():
                return stem.with_suffix(suffix)
    return None


def shipped_policies() -> dict[str, Path]:
    """The shipped policies: name -> its ``model.zip``, sorted by name."""
    root = policies_dir()
    if not root.is_dir():
        return {}
    return {d.name: d / "model.zip" for d in sorted(root.iterdir()) if (d / "model.zip").is_file()}


def resolve_policy(reference: str | Path) -> Path:
    """The saved model a policy reference means: an existing file, else a shipped policy's name.

    Raises:
        FileNotFoundError: neither (the message lists the shipped names).
    """
    path = Path(reference)
    if path.is_file():
        return path
    shipped = shipped_policies()
    if str(reference) in shipped:
        return shipped[str(reference)]
    raise FileNotFoundError(
        f"no saved model at {reference} and no shipped policy of that name; shipped: "
        f"{', '.join(shipped) or 'none'}"
    )


def policy_card(name: str) -> dict[str, Any]:
    """A shipped policy's ``card.yml`` (with its ``config.yml``'s env, operation and the hidden offset
    bound it was trained at)."""
    model = resolve_policy(name)
    _, config = run_config(model)
    card = yaml.safe_load((model.parent / "card.yml").read_text()) or {}
    return {
        "name": name,
        "env": config.get("env"),
        "operation": config.get("operation"),
        "perturbation": trained_perturbation(config),
        **card,
    }


def package_policy(model: Path, name: str, root: Path, description: str) -> Path:
    """Copy the trained policy ``model`` (a run's model, best model or checkpoint) into ``root/name``.

    Raises:
        ValueError: a bad name, or a model without a run config or observation statistics.
    """
    if not NAME.match(name):
        raise ValueError(f"a policy name is lower-case letters, digits and dashes, got {name!r}")
    folder, _ = run_config(model)
    stats = normalization_stats_for(model)
    if folder is None or stats is None or stats.suffix != ".npz":
        raise ValueError(f"{model} needs its run's config.yml and .npz observation statistics beside it")
    out = root / name
    out.mkdir(parents=True, exist_ok=True)
    with zipfile.ZipFile(model) as src, zipfile.ZipFile(out / "model.zip", "w", zipfile.ZIP_DEFLATED) as dst:
        for member in KEPT_MEMBERS:
            if member in src.namelist():
                info = zipfile.ZipInfo(member, date_time=(2020, 1, 1, 0, 0, 0))  # the same bytes every time
                dst.writestr(info, src.read(member), zipfile.ZIP_DEFLATED)
    shutil.copyfile(stats, out / "vecnormalize.npz")
    shutil.copyfile(folder / "config.yml", out / "config.yml")
    card = {
        "description": description,
        "source": model.as_posix(),
        "source_sha256": hashlib.sha256(model.read_bytes()).hexdigest(),
    }
    (out / "card.yml").write_text(yaml.safe_dump(card, sort_keys=False))
    return out / "model.zip"
