"""The ``connector-envs`` command line."""

from __future__ import annotations

import argparse
import json
import os
import sys
from collections.abc import Sequence
from pathlib import Path

from .graph import GraphError, load_graph
from .strategies.policy_files import UnsafePolicyFile


def _graph_cmd(args: argparse.Namespace) -> int:
    graph = load_graph(args.graph)
    if args.action == "validate":
        print(f"{args.graph}: valid ({len(graph.parts)} parts, {len(graph.operations())} operations)")
    elif args.action == "ops":
        from .plotting import describe

        for op in graph.operations():
            deps = ",".join(str(d + 1) for d in op.depends_on) or "-"
            print(f"{describe(op):60s} after {deps}")
    else:
        from .plotting import draw_graph

        out = Path(args.out or Path(args.graph).with_suffix(".png").name)
        out.parent.mkdir(parents=True, exist_ok=True)
        draw_graph(graph, out)
        print(f"wrote {out}")
    return 0


def _build_assets_cmd(args: argparse.Namespace) -> int:
    from .build_assets import build_all, check

    if args.check:
        diffs = check(args.tasks)
        for name, files in diffs.items():
            print(f"{name}: {'reproduced' if not files else 'DIFFERS: ' + ', '.join(files)}")
        return 0 if not any(diffs.values()) else 1
    for name in build_all(args.tasks):
        print(f"wrote assets/{name} and graphs/{name}.json")
    return 0


def _render_tasks_cmd(args: argparse.Namespace) -> int:
    from .render import render_task_pictures
    from .task import TASKS, load_task

    for name in args.tasks or TASKS:
        for path in render_task_pictures(load_task(name), Path(args.out) / name):
            print(f"wrote {path}")
    return 0


def _add_reuse_argument(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--reuse",
        nargs="+",
        default=[],
        metavar="TRIALS_JSONL",
        help="copy matching trials from these records instead of running them again "
        "(e.g. baselines/leaderboard-full/trials.jsonl for the scripted rows)",
    )
    parser.add_argument(
        "--in-process",
        action="store_true",
        help="run strategies in the trial's process (a little faster; only for code you own). Default: each "
        "in its own process, seeing only the observation and the public info",
    )


def _leaderboard_cmd(args: argparse.Namespace) -> int:
    from .benchmark import markdown, run_leaderboard
    from .benchmark.leaderboard import settings_for

    chosen = settings_for(
        Path(args.out),
        tasks=args.tasks,
        strategies=args.strategies,
        trials=args.trials,
        perturbation=args.perturbation,
        seed=args.seed,
    )
    board = run_leaderboard(
        Path(args.out),
        workers=args.workers,
        **chosen,
        backend=args.backend,
        report_only=args.report_only,
        reuse=args.reuse,
        isolate=not args.in_process,
    )
    print()
    print(markdown(board))
    print(f"wrote {args.out}/leaderboard.{{json,csv,md,png}} and {args.out}/trials.jsonl")
    if args.reference:
        _print_against_reference(board, Path(args.reference), Path(args.out))
    return 0


def _print_against_reference(board: dict, reference: Path, out: Path) -> None:
    """This run beside a reference run's tables (``REFERENCE/leaderboard.json``), written to
    ``OUT/against_reference.md`` too."""
    import json

    from .benchmark.report import reference_markdown

    path = reference / "leaderboard.json"
    if not path.is_file():
        raise FileNotFoundError(f"no leaderboard.json in {reference}: run or check out the reference first")
    ref = json.loads(path.read_text())
    mine, theirs = board.get("settings", {}), ref.get("settings", {})
    same_seeds = mine.get("seed") == theirs.get("seed") and mine.get("perturbation") == theirs.get(
        "perturbation"
    )
    how = (
        f"this run's trials are its first {mine.get('trials')} per operation (the same hidden offsets), so "
        "the difference is the sampling error of that many offsets"
        if same_seeds
        else "the same operations, other hidden offsets"
    )
    text = (
        f"Against {reference} ({ref['trials']} trials, {theirs.get('trials', '?')} per operation and "
        f"strategy): {how}.\n\n" + reference_markdown(board, ref, "reference")
    )
    (out / "against_reference.md").write_text(text)
    print(text)


def _train_cmd(args: argparse.Namespace) -> int:
    from .rl.train import train

    path = train(
        args.env,
        args.operation,
        args.algo,
        args.steps,
        args.seed,
        args.out,
        args.hyperparams,
        eval_freq=args.eval_freq,
        n_eval=args.eval_episodes,
        vec=args.vec,
        residual=args.residual,
    )
    print(f"wrote {path} (+ progress.csv, learning_curve.png, checkpoints/)")
    return 0


def _select_cmd(args: argparse.Namespace) -> int:
    from .rl.select import select_checkpoint

    result = select_checkpoint(args.run, args.episodes, args.workers)
    print("| training steps | validation success | median steps of successes |")
    print("|---|---|---|")
    for r in result["rows"]:
        label = f"{r['steps']} (final model)" if r["final"] else str(r["steps"])
        print(f"| {label} | {r['success']:.2f} | {r['median_steps']} |")
    base = result["baseline"]
    print(f"| {base['name']} | {base['success']:.2f} | {base['median_steps']} |")
    first, last = result["seeds"]
    print(f"\nselected (seeds {first}-{last}): {result['selected']}")
    print(f"wrote {args.run}/selection/ (selection.csv, selection.png, selected.yml, trials)")
    return 0


def _evaluate_cmd(args: argparse.Namespace) -> int:
    from .benchmark import markdown, run_leaderboard
    from .registry import ENV_IDS

    if args.env not in ENV_IDS:
        raise ValueError(f"unknown env {args.env!r}; valid: {', '.join(ENV_IDS)}")
    task = ENV_IDS[args.env]
    board = run_leaderboard(
        Path(args.out),
        tasks=[task],
        strategies=[f"policy:{args.policy}", *args.compare],
        trials=args.trials,
        workers=args.workers,
        operations=[args.operation],
        reuse=args.reuse,
        isolate=not args.in_process,
    )
    print(markdown(board))
    if args.compare:
        print(_paired_report(Path(args.out), f"policy:{args.policy}", args.compare, task, args.operation))
    return 0


def _paired_report(out: Path, policy: str, others: list[str], task: str, operation: int) -> str:
    """The policy against each compared strategy on the same trials (exact McNemar), also written to
    ``OUT/paired.md`` and ``OUT/paired.json``."""
    import json

    from .benchmark import load_records
    from .benchmark.paired import paired_comparison, paired_markdown
    from .benchmark.records import is_current, model_fingerprint

    versions = {n: model_fingerprint(n) for n in [policy, *others]}
    records = [
        r
        for r in load_records(out / "trials.jsonl")
        if r.strategy in versions and is_current(r, versions) and (r.task, r.operation) == (task, operation)
    ]
    comparisons = [paired_comparison(records, policy, other) for other in others]
    text = paired_markdown(comparisons)
    (out / "paired.md").write_text(text)
    (out / "paired.json").write_text(json.dumps([c.as_dict() for c in comparisons], indent=1) + "\n")
    return "Paired on the same trials (same hidden offsets):\n\n" + text


def _extraction_eval_cmd(args: argparse.Namespace) -> int:
    from .extraction.evaluate import baseline, evaluate, format_table, load_predictions, truth

    if args.write_truth:
        Path(args.write_truth).write_text(json.dumps(truth(), indent=1) + "\n")
        print(f"wrote the ground truth (a perfect prediction, and the file format) to {args.write_truth}")
        return 0
    rows = {}
    if args.predictions:
        rows[f"predictions ({Path(args.predictions).name})"] = evaluate(load_predictions(args.predictions))
    for name in ("random", "count_aware"):
        rows[f"{name} baseline (expected over {args.repeats} draws)"] = baseline(name, repeats=args.repeats)
    print(format_table(rows))
    return 0


def _render_manual_cmd(args: argparse.Namespace) -> int:
    from .extraction.renders import render_manual
    from .extraction.steps import steps
    from .task import load_task

    task = load_task(args.task)
    for path in render_manual(task, steps(task.graph), Path(args.out)):
        print(f"wrote {path}")
    return 0


def _demo_cmd(args: argparse.Namespace) -> int:
    from .demo import run_demo

    run_demo(Path(args.out))
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="connector-envs", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)

    g = sub.add_parser("graph", help="inspect an assembly graph JSON")
    g.add_argument(
        "action", choices=("show", "validate", "ops"), help="draw it, check it, or list its operations"
    )
    g.add_argument("graph", help="path to a graph JSON")
    g.add_argument("--out", help="image to write for 'show' (default: <graph name>.png)")
    g.set_defaults(func=_graph_cmd)

    b = sub.add_parser("build-assets", help="regenerate the shipped tasks' assets and graphs (deterministic)")
    b.add_argument("--tasks", nargs="+", help="subset of tasks (default: all)")
    b.add_argument("--check", action="store_true", help="rebuild in a temporary folder and compare hashes")
    b.set_defaults(func=_build_assets_cmd)

    r = sub.add_parser("render-tasks", help="assembled / exploded renders and graph drawings of the tasks")
    r.add_argument("--tasks", nargs="+", help="subset of tasks (default: all)")
    r.add_argument("--out", default="docs/tasks", help="output folder (one sub-folder per task)")
    r.set_defaults(func=_render_tasks_cmd)

    from .benchmark import FIRST_LEADERBOARD_SEED, default_workers
    from .task import TASKS

    lb = sub.add_parser(
        "leaderboard", help="the benchmark protocol: strategies x tasks x operations x trials"
    )
    # Settings default to what --out remembers (its settings.json), else to the paper's protocol.
    lb.add_argument("--tasks", nargs="+", help=f"subset of {', '.join(TASKS)} (default: all)")
    lb.add_argument(
        "--strategies",
        nargs="+",
        help="random, grid, hybrid, spiral, policy:PATH/model.zip or py:module:Class (default: the four scripted)",
    )
    lb.add_argument(
        "--trials", type=int, help="trials per operation and strategy (default: 100, the paper's)"
    )
    lb.add_argument("--perturbation", type=float, help="hidden offset bound, m (default: 0.003, the paper's)")
    lb.add_argument("--workers", type=int, default=default_workers(), help="parallel workers")
    lb.add_argument("--backend", choices=("process", "thread", "ray"), default="process")
    lb.add_argument("--seed", type=int, help=f"first seed (default: {FIRST_LEADERBOARD_SEED})")
    lb.add_argument("--out", default="out/leaderboard", help="output folder (a rerun resumes it)")
    lb.add_argument(
        "--report-only", action="store_true", help="run nothing: aggregate the trials already in --out"
    )
    lb.add_argument(
        "--reference",
        help="a leaderboard folder to hold this run against (e.g. baselines/leaderboard-full): the "
        "difference per task and strategy, and the order of the strategies per task",
    )
    _add_reuse_argument(lb)
    lb.set_defaults(func=_leaderboard_cmd)

    tr = sub.add_parser("train", help="train an RL policy (PPO or SAC) on one operation (needs the rl extra)")
    tr.add_argument("--env", required=True, help="e.g. Connector/Plane-v0")
    tr.add_argument("--operation", type=int, required=True)
    tr.add_argument("--algo", default="ppo", help="ppo or sac")
    tr.add_argument("--steps", type=int, default=200_000)
    tr.add_argument("--seed", type=int, default=0)
    tr.add_argument("--hyperparams", help="YAML file (default: connector_envs/rl/hyperparams.yml)")
    tr.add_argument("--eval-freq", type=int, default=10_000, help="env steps between callback evaluations")
    tr.add_argument(
        "--eval-episodes", type=int, default=10, help="episodes per callback evaluation (seeds below 10 000)"
    )
    tr.add_argument("--vec", choices=("dummy", "subproc"), default="dummy")
    tr.add_argument(
        "--residual",
        choices=("random", "grid", "hybrid"),
        help="train a correction of this scripted strategy's actions (residual RL) instead of a policy alone",
    )
    tr.add_argument("--out", default="out/train")
    tr.set_defaults(func=_train_cmd)

    sel = sub.add_parser(
        "select",
        help="choose a training run's checkpoint on validation seeds (9 000+), not the leaderboard's",
    )
    sel.add_argument("--run", required=True, help="the training run's --out folder")
    sel.add_argument("--episodes", type=int, default=50, help="validation trials per saved model")
    sel.add_argument("--workers", type=int, default=1)
    sel.set_defaults(func=_select_cmd)

    evp = sub.add_parser("evaluate", help="a trained policy under the leaderboard protocol")
    evp.add_argument("--policy", required=True, help="path to model.zip")
    evp.add_argument("--env", required=True)
    evp.add_argument("--operation", type=int, required=True)
    evp.add_argument("--trials", type=int, default=100)
    evp.add_argument("--workers", type=int, default=1)
    evp.add_argument(
        "--compare",
        nargs="*",
        default=["grid"],
        help="strategies to run beside it; each is compared with the policy trial by trial (exact McNemar)",
    )
    evp.add_argument("--out", default="out/evaluate")
    _add_reuse_argument(evp)
    evp.set_defaults(func=_evaluate_cmd)

    cp = sub.add_parser(
        "convert-policy",
        help="convert a run's pickled observation statistics (*.pkl) to .npz, which loads without running code",
    )
    cp.add_argument("run", help="a run folder (every *vecnormalize*.pkl under it is converted, then removed)")
    cp.add_argument(
        "--trust-pickle",
        action="store_true",
        help="required: converting unpickles the files, which runs any code their author put in them",
    )
    cp.set_defaults(func=_convert_policy_cmd)

    ev = sub.add_parser("extraction-eval", help="Table 1: Set / Pair matching of predicted connections")
    ev.add_argument("--predictions", help='JSON {"task": {"step": [["1A", "2C"], ...]}}')
    ev.add_argument("--repeats", type=int, default=200, help="draws per step for the random baselines")
    ev.add_argument("--write-truth", metavar="FILE", help="write the ground truth in the predictions format")
    ev.set_defaults(func=_extraction_eval_cmd)

    rm = sub.add_parser("render-manual", help="VLM inputs: labelled component renders and manual pages")
    rm.add_argument("task", help=f"one of {', '.join(TASKS)}")
    rm.add_argument("--out", required=True, help="output folder")
    rm.set_defaults(func=_render_manual_cmd)

    d = sub.add_parser("demo", help="end-to-end example: graphs, operations, pose alignment, drawings")
    d.add_argument("--out", default="out/demo", help="folder for the pictures")
    d.set_defaults(func=_demo_cmd)
    return parser


def _convert_policy_cmd(args: argparse.Namespace) -> int:
    from .strategies.policy_files import PICKLE_WARNING, convert_run

    run = Path(args.run)
    if not run.is_dir():
        raise FileNotFoundError(f"no run folder at {run}")
    pickles = sorted(run.rglob("*vecnormalize*.pkl"))
    if not args.trust_pickle:
        print(
            f"error: {len(pickles)} pickle(s) under {run}; converting means "
            + PICKLE_WARNING.format(path="them")
            + ". Pass --trust-pickle if you do.",
            file=sys.stderr,
        )
        return 2
    for npz in convert_run(run, warn=False):
        print(f"wrote {npz}")
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    # Headless rendering: MuJoCo picks its OpenGL backend when first imported, so choose it here.
    os.environ.setdefault("MUJOCO_GL", "egl")
    args = build_parser().parse_args(argv)
    try:
        return int(args.func(args))
    except (GraphError, FileNotFoundError, KeyError, ValueError, UnsafePolicyFile) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
