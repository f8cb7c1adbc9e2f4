"""connector-envs: connector-aware robotic assembly in MuJoCo (mortise-tenon joints, dowels, screws)."""

from .alignment import Pose, align, align_graph
from .graph import AssemblyGraph, GraphError, Operation, load_graph

__all__ = ["AssemblyGraph", "GraphError", "Operation", "Pose", "align", "align_graph", "load_graph"]
__version__ = "0.1.0"

# Gymnasium ids. max_episode_steps = 400 per insertion + 600 per screw (tests/test_env.py checks them).
from gymnasium.envs.registration import register as _register

ENV_IDS = {
    "Connector/Chair-v0": ("chair", 17 * 400 + 5 * 600),
    "Connector/ShoeShelf-v0": ("shoe_shelf", 3 * 400 + 8 * 600),
    "Connector/Plane-v0": ("plane", 12 * 400),
    "Connector/LegoFigure-v0": ("lego_figure", 8 * 400),
}
for _id, (_task, _steps) in ENV_IDS.items():
    _register(
        id=_id, entry_point="connector_envs.env:AssemblyEnv", kwargs={"task": _task}, max_episode_steps=_steps
    )
