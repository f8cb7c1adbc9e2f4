"""The benchmark layer: trial records and their store, the runner and its backends, the report, the
seed rule, and the leaderboard that ties them together (Section V-C)."""

from .leaderboard import run_leaderboard
from .paper import PAPER_TABLE4
from .records import TrialKey, TrialRecord, load_records
from .report import aggregate, markdown, operations_markdown, wilson, write_outputs
from .runner import check_strategy_names, default_workers, make_strategy, run_trial, trial_keys
from .seeds import EVAL_SEED_BASE, FIRST_LEADERBOARD_SEED, SEED_STRIDE, VALIDATION_SEED, env_seed

__all__ = [
    "EVAL_SEED_BASE",
    "FIRST_LEADERBOARD_SEED",
    "PAPER_TABLE4",
    "SEED_STRIDE",
    "VALIDATION_SEED",
    "TrialKey",
    "TrialRecord",
    "aggregate",
    "check_strategy_names",
    "default_workers",
    "env_seed",
    "load_records",
    "make_strategy",
    "markdown",
    "operations_markdown",
    "run_leaderboard",
    "run_trial",
    "trial_keys",
    "wilson",
    "write_outputs",
]
