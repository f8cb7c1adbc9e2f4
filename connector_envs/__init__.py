"""connector-envs: connector-aware robotic assembly in MuJoCo (mortise-tenon joints, dowels, screws)."""

from .alignment import Pose, align, align_graph
from .graph import AssemblyGraph, GraphError, Operation, load_graph

__all__ = ["AssemblyGraph", "GraphError", "Operation", "Pose", "align", "align_graph", "load_graph"]
__version__ = "0.1.0"
