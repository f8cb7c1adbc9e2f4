"""``connector-envs select``: choose a run's checkpoint on validation seeds, never on the leaderboard's.

Every saved model of a run (``checkpoints/model_N_steps.zip`` and the final ``model.zip``) runs the same
trials as the leaderboard protocol, on seeds from :data:`VALIDATION_SEED` (9 000, below the leaderboard's
10 000 and apart from the training streams), beside the run's residual base strategy (or the Grid Search)
on the same seeds. The evaluation callback does this during training on 10 episodes of a continuing
stream, which is too few to choose on (docs/rl.md); this runs as many as asked, resumably, in parallel,
after training or while it goes on.
"""

from __future__ import annotations

import re
import statistics
from pathlib import Path
from typing import Any

import yaml

from ..benchmark import FIRST_LEADERBOARD_SEED, VALIDATION_SEED, load_records, run_leaderboard
from ..benchmark.records import is_current
from ..protocol import Protocol
from ..registry import ENV_IDS
from ..strategies.names import policy_name
from ..strategies.policy_files import trained_protocol

_STEPS = re.compile(r"model_(\d+)_steps\.zip$")


def run_models(run: Path) -> list[tuple[int, Path]]:
    """The saved models of a run as (training steps, path), checkpoints in order, then ``model.zip`` (the
    final model: the checkpoint of the last step is saved before the last update, so the two differ).

    Raises:
        FileNotFoundError: ``run`` has no ``config.yml`` or no saved model.
    """
    config = run / "config.yml"
    if not config.is_file():
        raise FileNotFoundError(f"{run} is not a training run (no config.yml)")
    found = sorted(
        (int(m.group(1)), p)
        for p in (run / "checkpoints").glob("model_*_steps.zip")
        if (m := _STEPS.search(p.name))
    )
    if (run / "model.zip").is_file():
        found.append((int(yaml.safe_load(config.read_text())["steps"]), run / "model.zip"))
    if not found:
        raise FileNotFoundError(f"no saved model in {run} (model.zip or checkpoints/model_N_steps.zip)")
    return found


def select_checkpoint(
    run: str | Path,
    episodes: int = 50,
    workers: int = 1,
    baseline: str | None = None,
    progress: bool = True,
    from_step: int = 0,
    perturbation: float | None = None,
    protocol: Protocol | None = None,
) -> dict[str, Any]:
    """Run every saved model of ``run`` (and ``baseline``: by default the residual base strategy of the
    run, else the Grid Search) on ``episodes`` validation seeds and pick the most successful model, the
    earliest of equals. Writes ``run/selection/`` (the trials, resumable, with
    the leaderboard's tables), ``selection.csv``, ``selection.png`` and ``selected.yml``. ``from_step``
    keeps only the models saved at or after that training step (a rule fixed before looking, e.g. once a
    curriculum has reached the protocol's perturbation: fewer candidates also bias the pick less).
    The validation trials run under ``protocol``, by default the one the run trained under
    (:func:`trained_protocol`), with ``perturbation`` (m) changed if given.

    Returns:
        ``{"selected": path, "rows": [{"steps", "final", "model", "success", "median_steps"}, ...],
        "baseline": {"name", "success"}, "seeds": [first, last]}``.

    Raises:
        FileNotFoundError: not a training run, or no saved model in it.
        ValueError: ``episodes`` < 1, or more than fit below the leaderboard's seeds, or no model saved
            at or after ``from_step``.
    """
    run = Path(run)
    saved = run_models(run)
    models = [(steps, path) for steps, path in saved if steps >= from_step]
    if not models:
        raise ValueError(
            f"no model of {run} saved at or after step {from_step}; saved: {', '.join(str(s) for s, _ in saved)}"
        )
    if not 1 <= episodes <= FIRST_LEADERBOARD_SEED - VALIDATION_SEED:
        raise ValueError(
            f"episodes must be in [1, {FIRST_LEADERBOARD_SEED - VALIDATION_SEED}] (validation seeds stay below "
            f"the leaderboard's {FIRST_LEADERBOARD_SEED}), got {episodes}"
        )
    config = yaml.safe_load((run / "config.yml").read_text())
    baseline = baseline or (config.get("inputs") or {}).get("residual") or "grid"
    task, operation = ENV_IDS[config["env"]], int(config["operation"])
    validation = trained_protocol(config) if protocol is None else protocol
    if perturbation is not None:
        validation = validation.with_settings(perturbation=float(perturbation))
    bound = validation.perturbation
    names = [policy_name(path) for _, path in models]
    out = run / "selection"
    run_leaderboard(
        out,
        tasks=[task],
        strategies=[*names, baseline],
        trials=episodes,
        protocol=validation,
        workers=workers,
        seed=VALIDATION_SEED,
        operations=[operation],
        progress=progress,
        seeds="public",  # validation seeds are tuning seeds: the public rule, reproducible across selections
    )
    seeds = range(VALIDATION_SEED, VALIDATION_SEED + episodes)
    records = [
        r
        for r in load_records(out / "trials.jsonl")
        if r.seed in seeds and r.operation == operation and r.protocol_id == validation.sha and is_current(r)
    ]

    def summary(name: str) -> tuple[float, float | None]:
        mine = [r for r in records if r.strategy == name]
        won = [r.steps for r in mine if r.success]
        return sum(r.success for r in mine) / len(mine), (statistics.median(won) if won else None)

    rows = []
    for (steps, path), name in zip(models, names, strict=True):
        success, median = summary(name)
        final = path.name == "model.zip"
        rows.append(
            {"steps": steps, "final": final, "model": str(path), "success": success, "median_steps": median}
        )
    best = max(rows, key=lambda r: (r["success"], -r["steps"]))  # the earliest of equals
    base_success, base_median = summary(baseline)
    result = {
        "selected": best["model"],
        "rows": rows,
        "baseline": {"name": baseline, "success": base_success, "median_steps": base_median},
        "seeds": [seeds[0], seeds[-1]],
        "from_step": from_step,
        "perturbation": bound,
        "protocol": validation.record(),
    }
    (out / "selection.csv").write_text(
        "steps,final,model,success,median_steps\n"
        + "".join(
            f"{r['steps']},{r['final']},{r['model']},{r['success']:.4f},{r['median_steps']}\n" for r in rows
        )
        + f",,{baseline},{base_success:.4f},{base_median}\n"
    )
    (out / "selected.yml").write_text(yaml.safe_dump(result, sort_keys=False))
    _plot(result, out / "selection.png", f"{config['env']} operation {operation}")
    return result


def _plot(result: dict[str, Any], path: Path, title: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = result["rows"]
    fig, ax = plt.subplots(figsize=(6, 3.2))
    saved = [r for r in rows if not r["final"]]
    ax.plot([r["steps"] for r in saved], [r["success"] for r in saved], "o-", label="checkpoints")
    for r in rows:
        if r["final"]:
            ax.plot([r["steps"]], [r["success"]], "ks", mfc="none", ms=9, label="final model")
    ax.axhline(result["baseline"]["success"], color="gray", ls="--", label=result["baseline"]["name"])
    chosen = next(r for r in rows if r["model"] == result["selected"])
    ax.plot([chosen["steps"]], [chosen["success"]], "r*", ms=14, label="selected")
    first, last = result["seeds"]
    ax.set(xlabel="training steps", ylabel="success", ylim=(0, 1.02), title=f"{title}: seeds {first}-{last}")
    ax.legend(fontsize=7, loc="lower left")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
