"""The benchmark protocol (Section V-C): every operation of every task, N trials per strategy with the
uniform hidden perturbation; per-trial records appended to ``trials.jsonl`` (a rerun skips finished
trials), aggregates as JSON / CSV / Markdown and a bar chart beside the paper's Table 4.

Trial ``i`` of an operation uses seed ``seed + i`` for the env (the perturbation) and for the strategy's
own randomness; tuning used seeds below :data:`FIRST_LEADERBOARD_SEED`, which the leaderboard never does.
"""

from __future__ import annotations

import csv
import json
import os
import time
from collections import defaultdict
from collections.abc import Iterable, Sequence
from concurrent.futures import Future, ProcessPoolExecutor, ThreadPoolExecutor
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .task import TASKS

#: The leaderboard's seeds start here; strategies were tuned on seeds 0-999.
FIRST_LEADERBOARD_SEED = 10_000
#: Table 4 of the paper (Isaac Lab): an anchor from a different simulator, not a target.
PAPER_TABLE4 = {
    "random": {"chair": 0.039, "shoe_shelf": 0.033, "plane": 0.015, "lego_figure": 0.157},
    "grid": {"chair": 0.733, "shoe_shelf": 0.760, "plane": 0.687, "lego_figure": 0.707},
    "hybrid": {"chair": 0.767, "shoe_shelf": 0.816, "plane": 0.737, "lego_figure": 0.750},
}
TITLES = {"chair": "Chair", "shoe_shelf": "Shoe Shelf", "plane": "Plane", "lego_figure": "LEGO Figure"}


@dataclass(frozen=True)
class TrialKey:
    task: str
    operation: int
    strategy: str
    seed: int


@dataclass
class TrialRecord:
    task: str
    operation: int
    operation_type: str
    strategy: str
    seed: int
    success: bool
    fastened: bool
    translation_error: float
    rotation_error: float
    steps: int
    wall_time: float
    perturbation: float

    @property
    def key(self) -> TrialKey:
        return TrialKey(self.task, self.operation, self.strategy, self.seed)


def check_strategy_names(names: Sequence[str]) -> None:
    """Check strategy names before anything runs.

    Raises:
        KeyError: A name is neither a scripted strategy nor ``policy:PATH`` (the message lists the valid ones).
        FileNotFoundError: A ``policy:PATH`` names no file.
    """
    from .strategies import STRATEGIES

    bad = [n for n in names if n not in STRATEGIES and not n.startswith("policy:")]
    if bad:
        raise KeyError(f"unknown strategies {bad}; valid: {', '.join(STRATEGIES)} or policy:PATH/model.zip")
    absent = [n for n in names if n.startswith("policy:") and not Path(n.removeprefix("policy:")).is_file()]
    if absent:
        raise FileNotFoundError(f"no saved model at {[n.removeprefix('policy:') for n in absent]}")


def _strategy(name: str, seed: int) -> Any:
    from .strategies import STRATEGIES

    check_strategy_names([name])
    if name in STRATEGIES:
        return STRATEGIES[name](seed=seed)
    from .rl.policy import TrainedPolicy

    return TrainedPolicy(name.removeprefix("policy:"), seed=seed)


_ENVS: dict[tuple[str, int, float], Any] = {}


def run_trial(key: TrialKey, perturbation: float = 0.003) -> TrialRecord:
    """One trial: the strategy sees the env only through :class:`~connector_envs.strategies.HideGroundTruth`;
    the record is made from the unwrapped env's ground truth."""
    from .env import AssemblyEnv
    from .strategies import HideGroundTruth

    cache = (key.task, key.operation, perturbation)
    if cache not in _ENVS:  # one env per operation and worker: building a model costs ~50 ms
        _ENVS[cache] = HideGroundTruth(
            AssemblyEnv(key.task, operation=key.operation, perturbation=perturbation)
        )
    env = _ENVS[cache]
    strategy = _strategy(key.strategy, key.seed)
    t0 = time.perf_counter()
    obs, info = env.reset(seed=key.seed)
    strategy.reset(obs, info)
    steps, terminated, truncated = 0, False, False
    while not (terminated or truncated):
        obs, _, terminated, truncated, info = env.step(strategy.act(obs))
        steps += 1
    outcome = env.unwrapped.outcome()  # ground truth, read by the runner, never by the strategy
    return TrialRecord(
        key.task,
        key.operation,
        outcome.operation_type,
        key.strategy,
        key.seed,
        outcome.success,
        outcome.fastened,
        outcome.translation_error,
        outcome.rotation_error,
        steps,
        time.perf_counter() - t0,
        perturbation,
    )


def _run_batch(keys: list[TrialKey], perturbation: float) -> list[TrialRecord]:
    return [run_trial(k, perturbation) for k in keys]


def trial_keys(
    tasks: Iterable[str],
    strategies: Iterable[str],
    trials: int,
    seed: int,
    operations: Sequence[int] | None = None,
) -> list[TrialKey]:
    from .task import load_task

    keys = []
    for task in tasks:
        n_ops = len(load_task(task).graph.operations())
        for op in range(n_ops) if operations is None else operations:
            for strategy in strategies:
                keys += [TrialKey(task, op, strategy, seed + i) for i in range(trials)]
    return keys


def load_records(path: Path) -> list[TrialRecord]:
    if not path.exists():
        return []
    out = []
    for line in path.read_text().splitlines():
        if line.strip():
            try:
                out.append(TrialRecord(**json.loads(line)))
            except (json.JSONDecodeError, TypeError):
                continue  # a line cut short by an interruption: that trial runs again
    return out


def run_leaderboard(
    out: Path,
    tasks: Sequence[str] = TASKS,
    strategies: Sequence[str] = ("random", "grid", "hybrid"),
    trials: int = 100,
    perturbation: float = 0.003,
    workers: int = 1,
    seed: int = FIRST_LEADERBOARD_SEED,
    backend: str = "process",
    progress: bool = True,
    operations: Sequence[int] | None = None,
    report_only: bool = False,
    reuse: Sequence[Path] = (),
) -> dict[str, Any]:
    """Run (or resume) the protocol and write the aggregates; returns the leaderboard dictionary.

    Args:
        out: Output folder (``trials.jsonl``, ``leaderboard.{json,csv,md,png}``).
        tasks / strategies: Subsets (valid names listed in the errors).
        trials: Trials per operation and strategy.
        perturbation: Hidden offset bound (m).
        workers: Parallel workers; ``backend`` "process" (default: measured faster here), "thread" or
            "ray" (needs ``pip install connector-envs[ray]`` and a running or local Ray).
        seed: First seed.
        operations: Only these operation indices (e.g. the one a trained policy learned).
        report_only: Run nothing; write the aggregates of the trials already in ``trials.jsonl`` (the
            number still missing is in ``settings["missing"]`` and in the Markdown).
        reuse: Other ``trials.jsonl`` files whose records of the wanted trials (same task, operation,
            strategy, seed and perturbation) are copied into ``out`` instead of being run again, e.g. the
            scripted rows of a full protocol run beside a new policy. Trials are deterministic for a seed,
            so this is exact as long as the strategies and the simulation have not changed since; how many
            were copied is in ``settings["reused"]``.

    Raises:
        FileNotFoundError: a ``reuse`` file does not exist (before anything is written).
    """
    from tqdm import tqdm

    bad = [t for t in tasks if t not in TASKS]
    if bad:
        raise KeyError(f"unknown tasks {bad}; valid: {', '.join(TASKS)}")
    check_strategy_names(strategies)
    if trials < 1 or workers < 1:
        raise ValueError("trials and workers must be >= 1")
    if backend not in ("process", "thread", "ray"):
        raise ValueError(f"backend must be process, thread or ray, got {backend!r}")
    for source in reuse:
        if not Path(source).is_file():
            raise FileNotFoundError(f"no trial records to reuse at {source}")
    out.mkdir(parents=True, exist_ok=True)
    path = out / "trials.jsonl"
    existing = load_records(path)
    if path.exists() and len(existing) != len([ln for ln in path.read_text().splitlines() if ln.strip()]):
        # a line cut short by an interruption: keep the complete records, that trial runs again
        tmp = path.with_suffix(".tmp")
        tmp.write_text("".join(json.dumps(asdict(r)) + "\n" for r in existing))
        tmp.replace(path)
    elif path.exists() and path.stat().st_size and not path.read_bytes().endswith(b"\n"):
        with path.open("a") as f:
            f.write("\n")
    done = {r.key for r in existing if r.perturbation == perturbation}
    keys = trial_keys(tasks, strategies, trials, seed, operations)
    wanted = set(keys)
    copied = _copy_records(reuse, path, wanted - done, perturbation)
    done |= {r.key for r in copied}
    todo = [k for k in keys if k not in done]
    missing = len(todo) if report_only else 0
    todo = [] if report_only else todo
    # Batches of trials of one operation keep each worker's env cache warm.
    batches: list[list[TrialKey]] = []
    for k in todo:
        last = batches[-1][-1] if batches else None
        if last is not None and len(batches[-1]) < 8 and (last.task, last.operation) == (k.task, k.operation):
            batches[-1].append(k)
        else:
            batches.append([k])
    bar = tqdm(total=len(todo), desc="trials", disable=not progress, smoothing=0.05)
    with path.open("a") as sink:

        def write(records: list[TrialRecord]) -> None:
            for r in records:
                sink.write(json.dumps(asdict(r)) + "\n")
            sink.flush()
            bar.update(len(records))

        if backend == "ray":
            _run_ray(batches, perturbation, workers, write)
        elif workers == 1:
            for b in batches:
                write(_run_batch(b, perturbation))
        else:
            pool_cls = ProcessPoolExecutor if backend == "process" else ThreadPoolExecutor
            with pool_cls(max_workers=workers) as pool:
                futures: list[Future[list[TrialRecord]]] = [
                    pool.submit(_run_batch, b, perturbation) for b in batches
                ]
                for f in futures:
                    write(f.result())
    bar.close()
    records = [r for r in load_records(path) if r.key in wanted and r.perturbation == perturbation]
    board = aggregate(records)
    board["settings"] = {
        "tasks": list(tasks),
        "strategies": list(strategies),
        "trials": trials,
        "perturbation": perturbation,
        "seed": seed,
        "missing": missing,
        "reused": len(copied),
    }
    write_outputs(board, out)
    return board


def _copy_records(
    sources: Sequence[Path], path: Path, keys: set[TrialKey], perturbation: float
) -> list[TrialRecord]:
    """Append to ``path`` the records of ``keys`` found in ``sources`` (the first one found of each)."""
    copied: dict[TrialKey, TrialRecord] = {}
    for source in sources:
        for r in load_records(Path(source)):
            if r.key in keys and r.key not in copied and r.perturbation == perturbation:
                copied[r.key] = r
    if copied:
        with path.open("a") as sink:
            sink.writelines(json.dumps(asdict(r)) + "\n" for r in copied.values())
    return list(copied.values())


def _run_ray(batches: list[list[TrialKey]], perturbation: float, workers: int, write: Any) -> None:
    try:
        import ray
    except ImportError as exc:  # pragma: no cover - depends on the optional extra
        raise RuntimeError("--backend ray needs Ray: pip install 'connector-envs[ray]'") from exc
    if not ray.is_initialized():
        # RAY_ADDRESS (or `ray start --head` on this machine) joins a cluster; otherwise a local instance
        address = os.environ.get("RAY_ADDRESS")
        ray.init(
            address=address,
            num_cpus=None if address else workers,
            include_dashboard=False,
            log_to_driver=False,
        )
    remote = ray.remote(_run_batch)
    pending = [remote.remote(b, perturbation) for b in batches]
    while pending:
        ready, pending = ray.wait(pending, num_returns=1)
        write(ray.get(ready[0]))


def aggregate(records: list[TrialRecord]) -> dict[str, Any]:
    """Success rates: per operation, per task (mean over its operations, as Table 4), per connector type.

    Each task mean comes with the half-width of its 95 % confidence interval, clustered by seed: every
    operation of a task draws its hidden offset from the same seed, so the operations' outcomes for one
    seed are correlated. With ``m_s`` the mean success over the operations for seed ``s``, the half-width
    is ``1.96 * std(m_s) / sqrt(n_seeds)`` (for independent operations this is the binomial
    ``1.96 * sqrt(sum p (1 - p) / n) / k``).
    """
    per_op: dict[tuple[str, str, int], list[bool]] = defaultdict(list)
    per_type: dict[tuple[str, str], list[bool]] = defaultdict(list)
    per_seed: dict[tuple[str, str], dict[int, list[bool]]] = defaultdict(lambda: defaultdict(list))
    op_type: dict[tuple[str, int], str] = {}
    for r in records:
        per_op[(r.strategy, r.task, r.operation)].append(r.success)
        per_type[(r.strategy, r.operation_type)].append(r.success)
        per_seed[(r.strategy, r.task)][r.seed].append(r.success)
        op_type[(r.task, r.operation)] = r.operation_type
    tasks: dict[str, dict[str, float]] = defaultdict(dict)
    tasks_ci: dict[str, dict[str, float]] = defaultdict(dict)
    by_task: dict[tuple[str, str], list[float]] = defaultdict(list)
    for (strategy, task, _), v in per_op.items():
        by_task[(strategy, task)].append(float(np.mean(v)))
    for (strategy, task), rates in by_task.items():
        tasks[strategy][task] = float(np.mean(rates))
        seed_means = [float(np.mean(v)) for v in per_seed[(strategy, task)].values()]
        n = len(seed_means)
        tasks_ci[strategy][task] = (
            float(1.96 * np.std(seed_means, ddof=1) / np.sqrt(n)) if n > 1 else float("nan")
        )
    return {
        "tasks": {s: dict(sorted(v.items())) for s, v in sorted(tasks.items())},
        "tasks_ci95": {s: dict(sorted(v.items())) for s, v in sorted(tasks_ci.items())},
        "operations": [
            {
                "strategy": s,
                "task": t,
                "operation": o,
                "type": op_type[(t, o)],
                "trials": len(v),
                "success": float(np.mean(v)),
            }
            for (s, t, o), v in sorted(per_op.items())
        ],
        "connector_types": {f"{s}/{c}": float(np.mean(v)) for (s, c), v in sorted(per_type.items())},
        "trials": len(records),
        "mean_steps": float(np.mean([r.steps for r in records])) if records else 0.0,
        "wall_time": float(sum(r.wall_time for r in records)),
    }


def markdown(board: dict[str, Any]) -> str:
    tasks = [t for t in TASKS if any(t in v for v in board["tasks"].values())]
    lines = ["| strategy | " + " | ".join(TITLES[t] for t in tasks) + " |", "|---|" + "---|" * len(tasks)]
    ci = board.get("tasks_ci95", {})
    for s, v in board["tasks"].items():
        cells = [
            f"{v[t]:.3f} ± {ci[s][t]:.3f}" if t in ci.get(s, {}) else f"{v.get(t, float('nan')):.3f}"
            for t in tasks
        ]
        lines.append(f"| {s} (connector-envs, MuJoCo) | " + " | ".join(cells) + " |")
    for s, v in PAPER_TABLE4.items():
        if s in board["tasks"]:
            lines.append(f"| {s} (paper, Isaac Lab) | " + " | ".join(f"{v[t]:.3f}" for t in tasks) + " |")
    lines += ["", "| strategy / connector type | success |", "|---|---|"]
    lines += [f"| {k} | {v:.3f} |" for k, v in board["connector_types"].items()]
    settings = board.get("settings", {})
    lines += [
        "",
        f"{board['trials']} trials ({settings.get('trials', '?')} per operation and strategy), perturbation "
        f"{settings.get('perturbation', 0) * 1000:g} mm, seeds from {settings.get('seed', '?')}; "
        f"{board['wall_time'] / 60:.1f} min of trial time. The paper's rows come from a different simulator; "
        "± is the half-width of a 95 % confidence interval.",
    ]
    if settings.get("missing"):
        lines.append(f"**Incomplete**: {settings['missing']} trials of these settings have not run yet.")
    return "\n".join(lines) + "\n"


def operations_markdown(board: dict[str, Any]) -> str:
    """Success per operation: one row per (task, operation), one column per strategy."""
    strategies = sorted({row["strategy"] for row in board["operations"]})
    cells: dict[tuple[str, int], dict[str, float]] = defaultdict(dict)
    types: dict[tuple[str, int], str] = {}
    for row in board["operations"]:
        cells[(row["task"], row["operation"])][row["strategy"]] = row["success"]
        types[(row["task"], row["operation"])] = row["type"]
    order = sorted(cells, key=lambda k: (TASKS.index(k[0]) if k[0] in TASKS else len(TASKS), k[0], k[1]))
    lines = [
        "| task | operation | type | " + " | ".join(strategies) + " |",
        "|---|---|---|" + "---|" * len(strategies),
    ]
    for task, op in order:
        values = " | ".join(
            f"{cells[(task, op)][s]:.2f}" if s in cells[(task, op)] else "-" for s in strategies
        )
        lines.append(f"| {TITLES.get(task, task)} | {op} | {types[(task, op)]} | {values} |")
    return "\n".join(lines) + "\n"


def write_outputs(board: dict[str, Any], out: Path) -> None:
    (out / "leaderboard.json").write_text(json.dumps(board, indent=1) + "\n")
    with (out / "leaderboard.csv").open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["strategy", "task", "operation", "type", "trials", "success"])
        for row in board["operations"]:
            w.writerow(
                [
                    row["strategy"],
                    row["task"],
                    row["operation"],
                    row["type"],
                    row["trials"],
                    f"{row['success']:.4f}",
                ]
            )
    (out / "leaderboard.md").write_text(markdown(board) + "\nPer operation:\n\n" + operations_markdown(board))
    plot(board, out / "leaderboard.png")


def plot(board: dict[str, Any], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    tasks = [t for t in TASKS if any(t in v for v in board["tasks"].values())]
    strategies = list(board["tasks"])
    fig, ax = plt.subplots(figsize=(8, 4))
    width = 0.8 / max(1, len(strategies))
    x = np.arange(len(tasks))
    for i, s in enumerate(strategies):
        ours = [board["tasks"][s].get(t, 0.0) for t in tasks]
        bars = ax.bar(x + i * width, ours, width, label=f"{s} (ours)")
        if s in PAPER_TABLE4:
            ax.scatter(
                x + i * width,
                [PAPER_TABLE4[s][t] for t in tasks],
                marker="_",
                s=300,
                color="black",
                zorder=3,
                label="paper, Isaac Lab" if i == 0 else None,
            )
        for b, v in zip(bars, ours, strict=True):
            ax.text(b.get_x() + b.get_width() / 2, v + 0.01, f"{v:.2f}", ha="center", fontsize=7)
    ax.set_xticks(x + width * (len(strategies) - 1) / 2, [TITLES[t] for t in tasks])
    ax.set_ylim(0, 1.05)
    ax.set_ylabel("success rate (mean over operations)")
    ax.set_title(
        "Connection strategies (black ticks: the paper's Table 4, a different simulator)", fontsize=9
    )
    ax.legend(fontsize=7, ncols=2)
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)


def default_workers() -> int:
    return max(1, min(2, os.cpu_count() or 1))
