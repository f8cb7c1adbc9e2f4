"""Where the shipped data lives: ``graphs/``, ``assets/`` and ``policies/`` at the repository root in a
checkout, mapped into the wheel as ``connector_envs.data.graphs`` / ``.assets`` / ``.policies`` when
installed."""

from __future__ import annotations

from importlib import resources
from pathlib import Path

_CHECKOUT = Path(__file__).resolve().parent.parent


def in_checkout() -> bool:
    """Whether the package runs from a source checkout (its data folders are the repository's)."""
    return (_CHECKOUT / "pyproject.toml").is_file() and (_CHECKOUT / "graphs").is_dir()


def _root(folder: str) -> Path:
    local = _CHECKOUT / folder
    if local.is_dir() and in_checkout():
        return local
    return Path(str(resources.files(f"connector_envs.data.{folder}")))


def graphs_dir() -> Path:
    """Folder holding the task graphs ``<task>.json``."""
    return _root("graphs")


def assets_dir() -> Path:
    """Folder holding one Menagerie-style sub-folder per task."""
    return _root("assets")


def policies_dir() -> Path:
    """Folder holding one sub-folder per shipped trained policy (:mod:`connector_envs.strategies.shipped`)."""
    return _root("policies")
