"""Connection strategies: the shared interface, the scripted baselines and the wrapper that hides
ground truth from them."""

from .base import PUBLIC_INFO, HideGroundTruth, Strategy, public
from .search import STRATEGIES, ForcePositionHybrid, GridSearch, RandomSearch, grid_waypoints

__all__ = [
    "PUBLIC_INFO",
    "STRATEGIES",
    "ForcePositionHybrid",
    "GridSearch",
    "HideGroundTruth",
    "RandomSearch",
    "Strategy",
    "grid_waypoints",
    "public",
]
