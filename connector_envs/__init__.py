"""connector-envs: connector-aware robotic assembly in MuJoCo (mortise-tenon joints, dowels, screws).

Importing the package registers the Gymnasium ids and nothing heavier: the names below that need MuJoCo or
SciPy (the alignment, the graph, poses) are imported on first use. Every leaderboard trial's strategy
process is forked from a server that imported this package (39 MB instead of 87 MB with MuJoCo and SciPy
loaded), and forking and ending it costs the run less.
"""

from __future__ import annotations

import importlib
import os
import sys
from typing import TYPE_CHECKING, Any

from gymnasium.envs.registration import register as _register

from .registry import ENV_IDS, PANDA_ENV_IDS, TASK_INFO, TASKS

# A machine without a display renders offscreen through EGL unless told otherwise (image observations,
# rgb_array): MuJoCo reads MUJOCO_GL when it is imported, so it is set here, before anything imports it.
if sys.platform.startswith("linux") and not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
    os.environ.setdefault("MUJOCO_GL", "egl")

if TYPE_CHECKING:
    from .alignment import align, align_graph
    from .geometry import Pose
    from .graph import AssemblyGraph, GraphError, Operation, load_graph

__all__ = [
    "ENV_IDS",
    "TASKS",
    "AssemblyGraph",
    "GraphError",
    "Operation",
    "Pose",
    "align",
    "align_graph",
    "load_graph",
]
__version__ = "0.1.0"

#: The names imported on first use, and the module each lives in.
_LAZY = {
    "align": "alignment",
    "align_graph": "alignment",
    "Pose": "geometry",
    "AssemblyGraph": "graph",
    "GraphError": "graph",
    "Operation": "graph",
    "load_graph": "graph",
}


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        value = getattr(importlib.import_module(f".{_LAZY[name]}", __name__), name)
        globals()[name] = value  # looked up once
        return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted({*globals(), *_LAZY})


# Gymnasium ids. The entry point adds the TimeLimit of the episode made (one operation's budget with
# ``operation=k``, the sum of the operations' for the full task), so none is registered here.
for _info in TASK_INFO.values():
    _register(id=_info.env_id, entry_point="connector_envs.env:make_registered", kwargs={"task": _info.name})
for _id, _task in PANDA_ENV_IDS.items():
    _register(
        id=_id, entry_point="connector_envs.env:make_registered", kwargs={"task": _task, "robot": "panda"}
    )
