"""connector-envs: connector-aware robotic assembly in MuJoCo (mortise-tenon joints, dowels, screws)."""

from gymnasium.envs.registration import register as _register

from .alignment import align, align_graph
from .geometry import Pose
from .graph import AssemblyGraph, GraphError, Operation, load_graph
from .registry import ENV_IDS, TASK_INFO, TASKS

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

# Gymnasium ids. The entry point adds the TimeLimit of the episode made (one operation's budget with
# ``operation=k``, the sum of the operations' for the full task), so none is registered here.
for _info in TASK_INFO.values():
    _register(id=_info.env_id, entry_point="connector_envs.env:make_registered", kwargs={"task": _info.name})
