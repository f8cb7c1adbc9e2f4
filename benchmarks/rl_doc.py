"""The RL results on the fixed simulation, written from the committed runs under ``baselines/rl`` into the
``rl-fixed-results`` section of docs/rl.md, with their learning curves in docs/rl_fixed_curves.png.

Per run: what it trained (base, critic, algorithm), steps and wall time (``progress.csv``), how much of
the return's variance its critic explained over the second half of training (SB3's
``train/explained_variance``: the asymmetric critic's point), the pick on
validation seeds (``selection/selected.yml``) and the protocol evaluation of the pick
(``evaluation/paired.json``: 100 trials on seeds from 10 000, paired with the scripted strategies, at
the bound the run trained at: the protocol's 3 mm, or a variant's, named in the operation's cell).
A run that has not been selected or evaluated yet shows a dash there. Further evaluations of a pick
(``evaluation-*/``, e.g. more trials on the leaderboard's seeds) go into the ``rl-more-trials`` section.

    python benchmarks/rl_doc.py
"""

from __future__ import annotations

import csv
import json
from pathlib import Path
from typing import Any

import yaml
from docsection import write_section

from connector_envs.config import EnvConfig
from connector_envs.strategies.policy_files import trained_perturbation

ROOT = Path(__file__).resolve().parent.parent
RUNS = ROOT / "baselines" / "rl"
#: The runs trained on the fixed simulation, in the order the docs discuss them.
FIXED_RUNS = (
    "residual_hybrid_lego_op7_300k",
    "residual_hybrid_lego_op7_300k_seed1",
    "asym_residual_hybrid_lego_op7_300k",
    "lstm_residual_hybrid_lego_op7_150k",
    "ppo_asym_lego_op7_2m",
    "ppo_xyz_asym_lego_op7_600k",
    "ppo_xyz_asym_chair_op5_200k",
    "ppo_xyz_asym_shoe_shelf_op4_5mm_300k",
    "ppo_xyz_asym_shoe_shelf_op4_5mm_500k",
)
COMPARED = ("hybrid", "grid", "spiral")
#: The picks trained before the simulation's fixes, re-evaluated on it (``evaluation-fixed/``): run ->
#: (what the policy is, the operation in words).
PRE_FIX_RUNS = {
    "residual_grid_plane_op9_500k": ("residual PPO, 300 k", "Plane 9 (MT)"),
    "residual_grid_plane_op1_500k": ("residual PPO, 400 k", "Plane 1 (dowel)"),
    "timereward_grid_shoe_shelf_op1_500k": (
        "residual PPO (time reward), best_model (100 k)",
        "Shoe Shelf 1 (screw)",
    ),
}


def _progress(run: Path) -> list[dict[str, str]]:
    path = run / "progress.csv"
    return list(csv.DictReader(path.open())) if path.is_file() else []


def _what(config: dict[str, Any]) -> str:
    inputs = config.get("inputs") or {}
    parts = [config["algo"].replace("_", " ").upper().replace("RECURRENT PPO", "recurrent PPO")]
    parts.append(f"residual on {inputs['residual']}" if inputs.get("residual") else "no scripted base")
    if inputs.get("privileged_critic"):
        parts.append("asymmetric critic")
    if not inputs.get("residual") and list(inputs.get("controlled_axes", range(6))) == [0, 1, 2]:
        parts.append("translation only")
    if inputs.get("turn_engaged_screw"):
        parts.append("scripted turn once the screw engages")
    return ", ".join(parts)


def _operation(config: dict[str, Any]) -> str:
    """A run's operation in words, e.g. ``LegoFigure 7``."""
    return f"{config['env'].removeprefix('Connector/').removesuffix('-v0')} {config['operation']}"


def _comparisons(paired: Path) -> dict[str, dict[str, Any]]:
    """An evaluation's ``paired.json``: compared strategy -> its paired comparison with the policy."""
    return {c["b"]: c for c in json.loads(paired.read_text())}


def row(name: str) -> dict[str, str] | None:
    run = RUNS / name
    if not (run / "config.yml").is_file():
        return None
    config = yaml.safe_load((run / "config.yml").read_text())
    rows = _progress(run)
    done = int(float(rows[-1]["time/total_timesteps"])) if rows else 0
    wall = float(rows[-1]["time/time_elapsed"]) / 60 if rows else 0.0
    explained = [float(r["train/explained_variance"]) for r in rows if r.get("train/explained_variance")]
    half = explained[len(explained) // 2 :]
    bound = trained_perturbation(config)
    variant = "" if bound == EnvConfig.perturbation else f" ({bound * 1000:g} mm bound)"
    out = {
        "run": name,
        "critic": f"{sum(half) / len(half):.2f}" if half else "-",
        "what": _what(config),
        "task": _operation(config) + variant,
        "training": f"{done / 1000:.0f} k steps, {wall:.0f} min"
        + (f" (stopped; {int(config['steps']) // 1000} k asked)" if done < int(config["steps"]) else "")
        + (
            f" (resumed at {config['resumed_from']['steps'] / 1000:.0f} k: the minutes are the resumed part's)"
            if config.get("resumed_from")
            else ""
        ),
        "pick": "-",
        "protocol": "-",
    }
    selected = run / "selection" / "selected.yml"
    if selected.is_file():
        sel = yaml.safe_load(selected.read_text())
        chosen = next(r for r in sel["rows"] if r["model"] == sel["selected"])
        first, last = sel["seeds"]
        label = "final" if chosen["final"] else f"{chosen['steps'] // 1000} k"
        out["pick"] = (
            f"{label} of {len(sel['rows'])} models"
            + (f" (saved from {sel['from_step'] // 1000} k)" if sel.get("from_step") else "")
            + f": {chosen['success']:.2f} vs {sel['baseline']['name']} "
            f"{sel['baseline']['success']:.2f} ({last - first + 1} trials each)"
        )
    paired = run / "evaluation" / "paired.json"
    if paired.is_file():
        out["protocol"] = " | ".join(_paired_cells(paired, COMPARED))
    return out


def _paired_cells(paired: Path, compared: tuple[str, ...]) -> list[str]:
    """The policy's success rate, then each compared strategy's with the discordant pairs and exact p."""
    comparisons = _comparisons(paired)
    first = next(iter(comparisons.values()))
    return [f"**{first['a_successes'] / first['pairs']:.2f}**"] + [
        f"{comparisons[s]['b_successes'] / comparisons[s]['pairs']:.2f} ({comparisons[s]['only_a']} / "
        f"{comparisons[s]['only_b']}, p = {comparisons[s]['p_value']:.2g})"
        if s in comparisons
        else "-"
        for s in compared
    ]


def pre_fix() -> str:
    """The picks trained before the fixes on the fixed simulation, from their ``evaluation-fixed/``."""
    lines = [
        "| policy (validation pick) | operation | policy | grid | hybrid | spiral | paired against grid "
        "(policy only / grid only) |",
        "|---|---|---|---|---|---|---|",
    ]
    for name, (what, operation) in PRE_FIX_RUNS.items():
        comparisons = _comparisons(RUNS / name / "evaluation-fixed" / "paired.json")
        grid = comparisons["grid"]
        rates = [f"{grid['a_successes'] / grid['pairs']:.2f}"] + [
            f"{comparisons[s]['b_successes'] / comparisons[s]['pairs']:.2f}"
            for s in ("grid", "hybrid", "spiral")
        ]
        lines.append(
            f"| {what} | {operation} | {' | '.join(rates)} | {grid['only_a']} / {grid['only_b']}, "
            f"p = {grid['p_value']:.2g} |"
        )
    return "\n".join(lines)


def more_trials() -> str:
    """The further evaluations of the picks (``evaluation-*/`` of each run), one row each."""
    lines = [
        "| run | evaluation | operation | trials (seeds) | bound | policy | "
        + " | ".join(f"{s} (only policy / only {s}, McNemar p)" for s in COMPARED)
        + " |",
        "|---|---|---|---|---|---|" + "---|" * len(COMPARED),
    ]
    for name in FIXED_RUNS:
        for folder in sorted((RUNS / name).glob("evaluation-*")):
            if not (folder / "paired.json").is_file():
                continue
            settings = json.loads((folder / "settings.json").read_text())
            first, n = int(settings["seed"]), int(settings["trials"])
            task = _operation(yaml.safe_load((RUNS / name / "config.yml").read_text()))
            lines.append(
                f"| {name} | {folder.name} | {task} | {n} ({first}-{first + n - 1}) | "
                f"{settings['perturbation'] * 1000:g} mm | "
                + " | ".join(_paired_cells(folder / "paired.json", COMPARED))
                + " |"
            )
    return "\n".join(lines)


def markdown(rows: list[dict[str, str]]) -> str:
    lines = [
        "| run | policy | operation | training | critic's explained variance (second half) | "
        "validation pick (seeds 9 000+) | evaluation (100 trials, seeds 10 000+): policy | "
        + " | ".join(f"{s} (only policy / only {s}, McNemar p)" for s in COMPARED)
        + " |",
        "|---|---|---|---|---|---|---|" + "---|" * len(COMPARED),
    ]
    for r in rows:
        protocol = r["protocol"] if r["protocol"] != "-" else " | ".join(["-"] * (1 + len(COMPARED)))
        lines.append(
            f"| {r['run']} | {r['what']} | {r['task']} | {r['training']} | {r['critic']} | {r['pick']} | {protocol} |"
        )
    return "\n".join(lines)


def plot(names: list[str], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 3.6))
    for name in names:
        rows = _progress(RUNS / name)
        pts = [
            (float(r["time/total_timesteps"]), float(r["eval/success_rate"]))
            for r in rows
            if r.get("eval/success_rate")
        ]
        if pts:
            ax.plot([p[0] for p in pts], [p[1] for p in pts], "o-", ms=3, label=name)
    ax.set(xlabel="training steps", ylabel="evaluation callback success", ylim=(-0.02, 1.02))
    ax.set_title("fixed simulation: callback evaluations (20 episodes, seeds below 10 000)", fontsize=9)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main() -> None:
    rows = [r for r in (row(n) for n in FIXED_RUNS) if r is not None]
    text = markdown(rows)
    print(text)
    write_section(ROOT / "docs" / "rl.md", "rl-fixed-results", text)
    extra = more_trials()
    print(extra)
    write_section(ROOT / "docs" / "rl.md", "rl-more-trials", extra)
    write_section(ROOT / "docs" / "rl.md", "rl-pre-fix", pre_fix())
    plot([r["run"] for r in rows], ROOT / "docs" / "rl_fixed_curves.png")


if __name__ == "__main__":
    main()
