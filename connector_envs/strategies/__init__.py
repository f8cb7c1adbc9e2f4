"""Connection strategies: the one controller interface, the scripted baselines (Section V-C), the
reference strategies that check validity, learned policies, and the wrapper that hides ground truth."""

from .base import (
    PUBLIC_INFO,
    EachOperation,
    Episode,
    HideGroundTruth,
    Step,
    Strategy,
    public,
    run_episode,
    screw_turn,
)
from .reference import REFERENCE_STRATEGIES, BelievedTarget, Oracle
from .search import STRATEGIES, ForcePositionHybrid, GridSearch, RandomSearch, SpiralSearch, grid_waypoints

__all__ = [
    "PUBLIC_INFO",
    "REFERENCE_STRATEGIES",
    "STRATEGIES",
    "BelievedTarget",
    "EachOperation",
    "Episode",
    "ForcePositionHybrid",
    "GridSearch",
    "HideGroundTruth",
    "Oracle",
    "RandomSearch",
    "SpiralSearch",
    "Step",
    "Strategy",
    "grid_waypoints",
    "public",
    "run_episode",
    "screw_turn",
]
