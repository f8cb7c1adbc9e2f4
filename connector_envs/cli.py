"""The ``connector-envs`` command line."""

from __future__ import annotations

import argparse
import json
import os
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from .errors import ConnectorEnvsError
from .graph import load_graph
from .protocol import PAPER, PROTOCOLS, SETTINGS, Protocol, get_protocol, parse_settings
from .strategies.search import STRATEGIES


def _graph_path(value: str) -> Path:
    """A graph JSON from a shipped task's name or Gymnasium id, a task folder, or a path."""
    from .registry import ENV_IDS, TASKS
    from .resources import graphs_dir

    name = ENV_IDS.get(value, value)
    if name in TASKS:
        return graphs_dir() / f"{name}.json"
    path = Path(value)
    if path.is_dir() and (path / "graph.json").is_file():
        return path / "graph.json"
    if not path.is_file():
        raise FileNotFoundError(
            f"no graph at {value!r}: give a task ({', '.join(TASKS)}), a Gymnasium id, a task folder or a "
            "graph JSON"
        )
    return path


def _task_name(value: str) -> str:
    """A shipped task from its name or Gymnasium id; a task folder as it is."""
    from .registry import task_name

    return task_name(value)


def _graph_cmd(args: argparse.Namespace) -> int:
    path = _graph_path(args.graph)
    graph = load_graph(path)
    if args.action == "validate":
        print(f"{path}: valid ({len(graph.parts)} parts, {len(graph.operations())} operations)")
    elif args.action == "ops":
        from .plotting import describe

        for op in graph.operations():  # numbered from 0, as --operation and every table
            deps = ",".join(str(d) for d in op.depends_on) or "-"
            print(f"{describe(op):60s} after {deps}")
    else:
        from .plotting import draw_graph

        out = Path(args.out or path.with_suffix(".png").name)
        out.parent.mkdir(parents=True, exist_ok=True)
        draw_graph(graph, out)
        print(f"wrote {out}")
    return 0


def _build_assets_cmd(args: argparse.Namespace) -> int:
    from .build_assets import build_all, check
    from .resources import in_checkout

    if args.check:
        diffs = check(args.tasks)
        for name, files in diffs.items():
            print(f"{name}: {'reproduced' if not files else 'DIFFERS: ' + ', '.join(files)}")
        return 0 if not any(diffs.values()) else 1
    if args.out is None and not in_checkout():
        raise ValueError(
            "this is an installed package: its shipped assets are not rebuilt in place. Pass --out DIR "
            "(writes DIR/assets/<task>/ and DIR/graphs/<task>.json)"
        )
    out = Path(args.out) if args.out else None
    assets, graphs = (out / "assets", out / "graphs") if out else (None, None)
    for name in build_all(args.tasks, assets, graphs):
        where = out or Path(".")
        print(f"wrote {where / 'assets' / name} and {where / 'graphs' / (name + '.json')}")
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
        help="copy matching trials from these records instead of running them again: only records signed by "
        "their folder's runner and of this run's seed mode and seal (the committed tables are public-seed runs: "
        "with --public-seeds, e.g. baselines/leaderboard-full/trials.jsonl for the scripted rows)",
    )
    parser.add_argument(
        "--in-process",
        action="store_true",
        help="run strategies in the trial's process (a little faster; only for code you own). Default: each "
        "trial in a confined process of its own, seeing only the observation and the public info",
    )
    parser.add_argument(
        "--public-seeds",
        action="store_const",
        const="public",
        dest="seeds",
        help="use the public seed rule (for tuning and reproduction; the committed tables made before runs "
        "were sealed). Default: a sealed run (a secret of the run enters every trial's seeds; revealed in "
        "settings.json when the run is complete), or the folder's own mode when resuming",
    )
    parser.add_argument(
        "--trial-timeout",
        type=float,
        default=600.0,
        metavar="SECONDS",
        help="wall-clock seconds one trial may take before the strategy fails it (default 600)",
    )


def _leaderboard_cmd(args: argparse.Namespace) -> int:
    from .benchmark import markdown, run_leaderboard
    from .benchmark.evaluate import estimated_minutes, planned_trials
    from .benchmark.leaderboard import settings_for

    out = Path(args.out)
    if args.compact:
        from .benchmark.records import compact_records
        from .benchmark.store import exclusive

        if not out.is_dir():
            raise FileNotFoundError(f"no trial records at {out / 'trials.jsonl'}")
        with exclusive(out):  # never replace the file under a run that is appending to it
            kept, moved = compact_records(out / "trials.jsonl")
        print(f"kept {kept} current records in {out}/trials.jsonl; moved {moved} lines to trials.stale.jsonl")
        if not args.report_only:
            return 0
    if args.reveal:
        from .benchmark.leaderboard import reveal_pending

        print(f"revealed seal {reveal_pending(out)} in {out}/settings.json")
        return 0
    if args.time_limit is not None and not args.time_limit >= 0:
        raise ValueError(f"--time-limit must be >= 0 minutes, got {args.time_limit}")
    chosen = settings_for(
        out,
        tasks=[_task_name(t) for t in args.tasks] if args.tasks else None,
        strategies=args.strategies,
        trials=args.trials,
        perturbation=args.perturbation,
        seed=args.seed,
        seeds=args.seeds,
        protocol=args.protocol,
        track=args.track,
    )
    if args.set:  # changes of the protocol's settings: a protocol of their own (named and hashed)
        chosen["protocol"] = get_protocol(chosen["protocol"]).with_settings(**parse_settings(args.set))
    assembly = chosen["track"] == "assembly"
    if assembly and args.reference:  # refused before anything runs, not ignored after it
        raise ValueError("--reference compares per-operation rates: the assembly track has none to compare")
    if (chosen["trials"] is not None and chosen["trials"] < 1) or args.workers < 1:
        raise ValueError(f"--trials and --workers must be >= 1, got {chosen['trials']} and {args.workers}")
    if not args.report_only:
        n = planned_trials(chosen["tasks"], chosen["strategies"], chosen["trials"], assembly)
        minutes = estimated_minutes(n, chosen["tasks"], assembly, args.workers)
        print(
            f"plan: protocol {get_protocol(chosen['protocol']).name}; track {chosen['track']}; tasks "
            f"{', '.join(chosen['tasks'])}; strategies {', '.join(chosen['strategies'])}; "
            f"{chosen['trials']} per {'task' if assembly else 'operation'} = {n} trials, about {minutes:.0f} min "
            f"on {args.workers} workers (trials already in {out} are not run again)"
        )
        if args.trials is None and not (out / "settings.json").is_file():
            print(
                "error: give --trials: --trials 100 is the paper's protocol (the run above), --trials 5 a "
                "quick table (what `make run` does)",
                file=sys.stderr,
            )
            return 2
    board = run_leaderboard(
        Path(args.out),
        workers=args.workers,
        **chosen,
        backend=args.backend,
        report_only=args.report_only,
        reuse=args.reuse,
        isolate=not args.in_process,
        trial_timeout=args.trial_timeout,
        time_limit=None if args.time_limit is None else 60 * args.time_limit,
    )
    print()
    if board["settings"]["missing"] and not args.report_only:
        print(f"stopped before the end: {board['settings']['missing']} trials left for a later run")
    if assembly:
        from .benchmark.assembly import assembly_markdown

        print(assembly_markdown(board))
        print(f"wrote {args.out}/assembly.{{json,md,png}} and {args.out}/trials.jsonl")
        return 0
    print(markdown(board))
    print(f"wrote {args.out}/leaderboard.{{json,csv,md,png,html}} and {args.out}/trials.jsonl")
    if args.reference:
        from .benchmark.evaluate import against_reference

        print(against_reference(board, Path(args.reference), Path(args.out)))
    return 0


def _train_cmd(args: argparse.Namespace) -> int:
    from .registry import TASK_INFO
    from .rl.train import train

    task = _task_name(args.env)
    path = train(
        TASK_INFO[task].env_id if task in TASK_INFO else args.env,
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
        torch_threads=args.torch_threads,
        resume_from=args.resume_from,
        protocol=_given_protocol(args),
    )
    print(f"wrote {path} (+ progress.csv, learning_curve.png, checkpoints/)")
    return 0


def _select_cmd(args: argparse.Namespace) -> int:
    from .rl.select import select_checkpoint

    result = select_checkpoint(
        args.run,
        args.episodes,
        args.workers,
        baseline=args.baseline,
        from_step=args.from_step,
        perturbation=args.perturbation,
        protocol=_given_protocol(args),
    )
    print("| training steps | validation success | median steps of successes |")
    print("|---|---|---|")
    for r in result["rows"]:
        label = f"{r['steps']} (final model)" if r["final"] else str(r["steps"])
        print(f"| {label} | {r['success']:.2f} | {r['median_steps']} |")
    base = result["baseline"]
    print(f"| {base['name']} | {base['success']:.2f} | {base['median_steps']} |")
    first, last = result["seeds"]
    print(f"\nselected (seeds {first}-{last}, {result['perturbation'] * 1000:g} mm): {result['selected']}")
    print(f"wrote {args.run}/selection/ (selection.csv, selection.png, selected.yml, trials)")
    return 0


def _evaluate_cmd(args: argparse.Namespace) -> int:
    from .benchmark import FIRST_LEADERBOARD_SEED, markdown, run_leaderboard
    from .benchmark.evaluate import paired_report, plan_evaluation

    protocol = _asked_protocol(args)
    plan = plan_evaluation(
        args.policy, _task_name(args.env), args.operation, protocol, args.out, args.allow_mismatch
    )
    for note in plan.notes:
        print(f"note: {note}", file=sys.stderr)
    task, out = _task_name(args.env), plan.out
    board = run_leaderboard(
        out,
        tasks=[task],
        strategies=[plan.strategy, *args.compare],
        trials=args.trials,
        protocol=protocol,
        workers=args.workers,
        operations=[args.operation],
        reuse=args.reuse,
        isolate=not args.in_process,
        seeds=args.seeds,
        trial_timeout=args.trial_timeout,
    )
    print(markdown(board))
    if args.compare:
        print(paired_report(out, plan.strategy, args.compare, task, args.operation, protocol.sha))
    written = "leaderboard.{json,csv,md,png,html}, trials.jsonl" + (
        ", paired.{md,json}" if args.compare else ""
    )
    if args.video:
        from .render import record_episode

        _, success = record_episode(  # the protocol's first trial, as its record
            task,
            args.operation,
            plan.strategy,
            FIRST_LEADERBOARD_SEED,
            out / "video.gif",
            protocol=protocol,
        )
        written += f", video.gif (the first trial: {'success' if success else 'failure'})"
    print(f"wrote {out}/ ({written})")
    return 0


def _given_protocol(args: argparse.Namespace) -> Protocol | None:
    """The protocol a command's ``--protocol`` and ``--set`` name, ``None`` if neither is given."""
    if not (args.protocol or args.set):
        return None
    return get_protocol(args.protocol).with_settings(**parse_settings(args.set))


def _asked_protocol(args: argparse.Namespace) -> Protocol:
    """The protocol a command's ``--protocol``, ``--set`` and ``--perturbation`` name (the paper's if none)."""
    protocol = _given_protocol(args) or PAPER
    if getattr(args, "perturbation", None) is not None:
        protocol = protocol.with_settings(perturbation=args.perturbation)
    return protocol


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

    task = load_task(_task_name(args.task))
    for path in render_manual(task, steps(task.graph), Path(args.out)):
        print(f"wrote {path}")
    return 0


def _scene_env(args: argparse.Namespace):
    from .env import AssemblyEnv
    from .registry import PANDA_ENV_IDS, task_name

    protocol = _asked_protocol(args)
    if args.task in PANDA_ENV_IDS:  # Connector/<Task>-Panda-v0: the arm's scene
        protocol = protocol.with_settings(robot="panda")
    env = AssemblyEnv(task_name(args.task, arm_ids=True), operation=args.operation, protocol=protocol)
    env.reset(seed=args.seed)
    return env


def _view_cmd(args: argparse.Namespace) -> int:
    from .env import has_display

    if not has_display():
        raise ValueError(
            "view opens MuJoCo's viewer window, and this machine has no display (DISPLAY / WAYLAND_DISPLAY "
            "unset): `connector-envs export` writes the scene to open elsewhere with python -m mujoco.viewer"
        )
    from mujoco import viewer

    env = _scene_env(args)
    if args.strategy is None:  # the scene to explore: MuJoCo's physics, no connection mechanics
        viewer.launch(env.model, env.data)
        return 0
    import time

    from .strategies import Episode, HideGroundTruth
    from .strategies.isolated import make_strategy

    episode = Episode(HideGroundTruth(env), make_strategy(args.strategy, args.seed), seed=args.seed)
    with viewer.launch_passive(env.model, env.data) as window:
        steps = iter(episode)
        while window.is_running() and next(steps, None) is not None:  # no step once the window is closed
            window.sync()
            time.sleep(1.0 / env.metadata["render_fps"])
        outcome = env.outcome()
        print(f"{args.strategy}: {'success' if outcome.success else 'failure'} ({outcome})")
        while window.is_running():  # until the user closes the window
            time.sleep(0.2)
    return 0


def _export_cmd(args: argparse.Namespace) -> int:
    from .export import export_scene

    path = export_scene(_scene_env(args), Path(args.out))
    print(f"wrote {path} and {path.parent / 'meshes'}/; open it with: python -m mujoco.viewer --mjcf={path}")
    return 0


def _collect_cmd(args: argparse.Namespace) -> int:
    from .collect import collect

    folder = collect(
        _task_name(args.task),
        args.operation,
        args.strategy,
        args.episodes,
        Path(args.out),
        seed=args.seed,
        protocol=_asked_protocol(args),
        name=args.name,
    )
    print(f"wrote {folder} (Minari dataset; load it with MINARI_DATASETS_PATH={args.out})")
    return 0


def _demo_cmd(args: argparse.Namespace) -> int:
    from .demo import run_demo

    run_demo(Path(args.out))
    return 0


class _HelpFormatter(argparse.HelpFormatter):
    """Shows each option's default where it has one (not None, not a flag's False)."""

    def _get_help_string(self, action: argparse.Action) -> str:
        text = action.help or ""
        default = action.default
        if (
            "%(default)" in text
            or default in (None, False, [], argparse.SUPPRESS)
            or not action.option_strings
        ):
            return text
        return f"{text} (default: %(default)s)"


class _Parser(argparse.ArgumentParser):
    def __init__(self, *args, **kwargs):
        kwargs.setdefault("formatter_class", _HelpFormatter)
        super().__init__(*args, **kwargs)


def _add_protocol_arguments(parser: argparse.ArgumentParser, help_text: str) -> None:
    """``--protocol NAME`` and ``--set FIELD=VALUE`` (repeatable), built from the protocol's dataclass."""
    parser.add_argument("--protocol", choices=list(PROTOCOLS), help=help_text)
    parser.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="FIELD=VALUE",
        help=f"change one of the protocol's settings (repeatable): {', '.join(SETTINGS)}",
    )


class _Version(argparse.Action):
    """``--version``: the package's version and the simulation's (records carry the latter)."""

    def __init__(self, option_strings: Sequence[str], dest: str = argparse.SUPPRESS, **kwargs: Any) -> None:
        super().__init__(option_strings, dest, nargs=0, help="print the version and exit", **kwargs)

    def __call__(self, parser: argparse.ArgumentParser, *args: Any) -> None:
        import connector_envs

        from .benchmark.records import SIMULATION_VERSION

        print(f"connector-envs {connector_envs.__version__} (simulation version {SIMULATION_VERSION})")
        parser.exit()


def _either(names: Sequence[str]) -> str:
    """``a, b or c``: the valid names, as a help text lists them."""
    names = list(names)
    return ", ".join(names[:-1]) + f" or {names[-1]}" if len(names) > 1 else "".join(names)


def build_parser() -> argparse.ArgumentParser:
    from .registry import TASKS
    from .rl.train import ALGOS, VEC_KINDS

    parser = argparse.ArgumentParser(prog="connector-envs", description=__doc__)
    parser.add_argument("--version", action=_Version)
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    g = sub.add_parser("graph", help="inspect an assembly graph JSON")
    g.add_argument(
        "action", choices=("show", "validate", "ops"), help="draw it, check it, or list its operations"
    )
    g.add_argument("graph", help=f"a task ({TASKS[0]}, ...), its Gymnasium id, a task folder or a graph JSON")
    g.add_argument("--out", help="image to write for 'show' (default: <graph name>.png)")
    g.set_defaults(func=_graph_cmd)

    b = sub.add_parser("build-assets", help="regenerate the shipped tasks' assets and graphs (deterministic)")
    b.add_argument("--tasks", nargs="+", help="subset of tasks (default: all)")
    b.add_argument("--check", action="store_true", help="rebuild in a temporary folder and compare hashes")
    b.add_argument(
        "--out",
        help="write DIR/assets/<task>/ and DIR/graphs/ (default: the checkout's own; required installed)",
    )
    b.set_defaults(func=_build_assets_cmd)

    r = sub.add_parser("render-tasks", help="assembled / exploded renders and graph drawings of the tasks")
    r.add_argument("--tasks", nargs="+", help="subset of tasks (default: all)")
    r.add_argument(
        "--out",
        default="out/tasks",
        help="output folder (one sub-folder per task; docs/tasks holds the committed ones)",
    )
    r.set_defaults(func=_render_tasks_cmd)

    from .benchmark import FIRST_LEADERBOARD_SEED, default_workers
    from .benchmark.runner import BACKENDS, TRACKS

    lb = sub.add_parser(
        "leaderboard", help="the benchmark protocol: strategies x tasks x operations x trials"
    )
    # Settings default to what --out remembers (its settings.json), else to the paper's protocol.
    lb.add_argument("--tasks", nargs="+", help=f"subset of {', '.join(TASKS)} (default: all)")
    lb.add_argument(
        "--strategies",
        nargs="+",
        help=f"{', '.join(STRATEGIES)}, policy:PATH/model.zip, policy:NAME (a shipped policy) or "
        f"py:module:Class (default: the {len(STRATEGIES)} scripted)",
    )
    lb.add_argument(
        "--trials",
        type=int,
        help="trials per operation and strategy: 100 is the paper's protocol (21 200 trials; the plan printed "
        "first says how long), 5 a quick table; required for a new --out (a resumed one remembers it)",
    )
    _add_protocol_arguments(
        lb,
        "the protocol: every setting that changes a trial's outcome (default: paper, the paper's Table 4; a "
        "resumed --out remembers it)",
    )
    lb.add_argument(
        "--perturbation", type=float, help="hidden offset bound, m (the protocol's: 0.003 for paper)"
    )
    lb.add_argument("--workers", type=int, default=default_workers(), help="parallel workers")
    lb.add_argument("--backend", choices=BACKENDS, default="process", help="how the workers run")
    lb.add_argument("--seed", type=int, help=f"first seed (default: {FIRST_LEADERBOARD_SEED})")
    lb.add_argument(
        "--track",
        choices=TRACKS,
        help="operations: each operation an episode of its own (the paper's protocol; the default); assembly: "
        "each task's whole assembly as one episode, every operation with its own hidden offset, --trials per "
        "task (a resumed --out remembers it)",
    )
    lb.add_argument("--out", default="out/leaderboard", help="output folder (a rerun resumes it)")
    lb.add_argument(
        "--report-only", action="store_true", help="run nothing: aggregate the trials already in --out"
    )
    lb.add_argument(
        "--compact",
        action="store_true",
        help="run nothing: keep only the current records in --out/trials.jsonl (each trial once, this simulation "
        "and strategy version), moving the rest to trials.stale.jsonl; with --report-only, then rebuild the tables",
    )
    lb.add_argument(
        "--time-limit",
        type=float,
        metavar="MINUTES",
        help="start no new operation after this many minutes; a sealed run then reveals its secret, so the "
        "trials run so far can be reproduced anywhere, and a later run into --out runs the rest under a new "
        "one (for a run that continues on another machine: a pending secret stays on the machine that ran it)",
    )
    lb.add_argument(
        "--reveal",
        action="store_true",
        help="run nothing: reveal the pending secret of an interrupted sealed run into --out (killed, or "
        "stopped without --time-limit), so its trials can be reproduced; the rest run under a new secret",
    )
    lb.add_argument(
        "--reference",
        help="a leaderboard folder to hold this run against (e.g. baselines/leaderboard-full): the "
        "difference per task and strategy, and the order of the strategies per task",
    )
    _add_reuse_argument(lb)
    lb.set_defaults(func=_leaderboard_cmd)

    tr = sub.add_parser(
        "train", help="train an RL policy (PPO, SAC or recurrent PPO) on one operation (needs the rl extra)"
    )
    tr.add_argument(
        "--env", required=True, help="a task or its Gymnasium id, e.g. plane or Connector/Plane-v0"
    )
    tr.add_argument("--operation", type=int, required=True, help="operation number (from 0)")
    _add_protocol_arguments(
        tr, "the protocol to train under (default: paper; the hyperparameters' env_kwargs change it further)"
    )
    tr.add_argument("--algo", default="ppo", help=f"{_either(ALGOS)} (sb3-contrib)")
    tr.add_argument("--steps", type=int, default=200_000)
    tr.add_argument("--seed", type=int, default=0)
    tr.add_argument("--hyperparams", help="YAML file (default: connector_envs/rl/hyperparams.yml)")
    tr.add_argument("--eval-freq", type=int, default=10_000, help="env steps between callback evaluations")
    tr.add_argument(
        "--eval-episodes", type=int, default=10, help="episodes per callback evaluation (seeds below 10 000)"
    )
    tr.add_argument(
        "--vec",
        choices=VEC_KINDS,
        default="dummy",
        help="dummy: every env in this process; grouped: one process per core, each stepping a group of the "
        "envs; subproc: a process per env (docs/benchmarks.md measures them)",
    )
    tr.add_argument(
        "--residual",
        choices=tuple(STRATEGIES),
        help="train a correction of this scripted strategy's actions (residual RL) instead of a policy alone",
    )
    tr.add_argument(
        "--torch-threads",
        type=int,
        default=1,
        help="torch's threads (the envs step in the same process: more threads contend for the cores)",
    )
    tr.add_argument(
        "--resume-from",
        help="go on training a saved model (model.zip or a checkpoint) of an earlier run with the same "
        "settings (pass its hyperparams.yml) up to --steps in all, into a new --out",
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
    sel.add_argument(
        "--baseline", help="strategy run beside the models (default: the run's residual base, else grid)"
    )
    sel.add_argument(
        "--from-step",
        type=int,
        default=0,
        help="only the models saved at or after this training step (e.g. once a curriculum is complete)",
    )
    _add_protocol_arguments(
        sel, "the protocol of the validation trials (default: the one the run trained under)"
    )
    sel.add_argument(
        "--perturbation",
        type=float,
        help="hidden offset bound of the validation trials, m (default: the one the run trained at)",
    )
    sel.set_defaults(func=_select_cmd)

    evp = sub.add_parser("evaluate", help="a trained policy under the leaderboard protocol")
    evp.add_argument(
        "--policy",
        required=True,
        help="path to a model.zip, or a shipped policy's name (connector-envs policies)",
    )
    evp.add_argument(
        "--env", required=True, help="a task or its Gymnasium id, e.g. plane or Connector/Plane-v0"
    )
    evp.add_argument("--operation", type=int, required=True, help="operation number (from 0)")
    evp.add_argument(
        "--video",
        action="store_true",
        help="also write video.gif of the protocol's first trial: every step, close up, with the wrist force",
    )
    evp.add_argument(
        "--allow-mismatch",
        action="store_true",
        help="run a policy on another env or operation than its run's config.yml says it was trained on",
    )
    evp.add_argument("--trials", type=int, default=100)
    evp.add_argument("--workers", type=int, default=1)
    evp.add_argument(
        "--compare",
        nargs="*",
        default=["grid"],
        help="strategies to run beside it; each is compared with the policy trial by trial (exact McNemar)",
    )
    _add_protocol_arguments(
        evp,
        "the protocol to evaluate under (default: paper); its differences from the "
        "one the policy trained under are named",
    )
    evp.add_argument(
        "--perturbation",
        type=float,
        help="hidden offset bound, m (the protocol's: 3 mm for paper; another bound is a variant, e.g. the "
        "sensitivity study's 0.005)",
    )
    evp.add_argument("--out", help="output folder (default: out/evaluate/<run>/<task>-op<k>[-<bound>mm])")
    _add_reuse_argument(evp)
    evp.set_defaults(func=_evaluate_cmd)

    pol = sub.add_parser(
        "policies", help="the shipped trained policies (use as policy:NAME or --policy NAME)"
    )
    pol.set_defaults(func=_policies_cmd)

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
    ev.add_argument(
        "--repeats",
        type=int,
        default=500,
        help="draws per step for the random baselines (docs/extraction.md: 500)",
    )
    ev.add_argument("--write-truth", metavar="FILE", help="write the ground truth in the predictions format")
    ev.set_defaults(func=_extraction_eval_cmd)

    rm = sub.add_parser("render-manual", help="VLM inputs: labelled component renders and manual pages")
    rm.add_argument("task", help=f"one of {', '.join(TASKS)} (or its Gymnasium id)")
    rm.add_argument("--out", required=True, help="output folder")
    rm.set_defaults(func=_render_manual_cmd)

    for name, text in (
        ("view", "MuJoCo's viewer on a task's scene as the env builds it (needs a display)"),
        ("export", "a task's scene as a self-contained MJCF folder (scene.xml + meshes) for MuJoCo's tools"),
    ):
        sc = sub.add_parser(name, help=text)
        sc.add_argument(
            "task",
            help=f"{', '.join(TASKS)}, a Gymnasium id (a -Panda-v0 one: the arm's scene) or a task folder",
        )
        sc.add_argument("--operation", type=int, help="one operation (from 0); default: the full task")
        sc.add_argument("--seed", type=int, default=0, help="reset seed (the hidden offset)")
        _add_protocol_arguments(sc, "the protocol of the scene's episode (default: paper)")
        sc.add_argument("--perturbation", type=float, help="hidden offset bound, m (the protocol's)")
        if name == "view":
            sc.add_argument("--strategy", help=f"watch a strategy ({', '.join(STRATEGIES)}) do it")
            sc.set_defaults(func=_view_cmd)
        else:
            sc.add_argument("--out", required=True, help="output folder")
            sc.set_defaults(func=_export_cmd)

    co = sub.add_parser(
        "collect", help="record a strategy's episodes into a Minari dataset (needs the data extra)"
    )
    co.add_argument("task", help=f"{', '.join(TASKS)} or its Gymnasium id")
    co.add_argument("--operation", type=int, required=True, help="operation number (from 0)")
    co.add_argument("--strategy", default="spiral", help=_either(STRATEGIES))
    co.add_argument("--episodes", type=int, default=100)
    co.add_argument("--seed", type=int, default=0, help="first seed (all below the leaderboard's 10000)")
    _add_protocol_arguments(co, "the protocol of the episodes (default: paper)")
    co.add_argument("--perturbation", type=float, help="hidden offset bound, m (the protocol's)")
    co.add_argument("--name", help="Minari dataset id (default: connector-envs/<task>-op<k>-<strategy>-v0)")
    co.add_argument("--out", default="datasets", help="the MINARI_DATASETS_PATH to write to")
    co.set_defaults(func=_collect_cmd)

    d = sub.add_parser("demo", help="end-to-end example: graphs, operations, pose alignment, drawings")
    d.add_argument("--out", default="out/demo", help="folder for the pictures")
    d.set_defaults(func=_demo_cmd)
    return parser


def _policies_cmd(args: argparse.Namespace) -> int:
    from .strategies.shipped import policy_card, shipped_policies

    for name in shipped_policies():
        card = policy_card(name)
        print(f"{name}: {card['env']} operation {card['operation']} - {card.get('description', '')}")
    return 0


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


#: Modules of the optional extras (pyproject.toml), for the error a missing one gives.
EXTRAS = {
    "stable_baselines3": "rl",
    "torch": "rl",
    "sb3_contrib": "rl",
    "manifold3d": "assets",
    "coacd": "assets",
    "ray": "ray",
    "dm_env": "dm",
    "minari": "data",
    "h5py": "data",
}


def main(argv: Sequence[str] | None = None) -> int:
    # Headless rendering: MuJoCo picks its OpenGL backend when first imported, so choose it here.
    os.environ.setdefault("MUJOCO_GL", "egl")
    args = build_parser().parse_args(argv)
    try:
        return int(args.func(args))
    except ModuleNotFoundError as exc:
        extra = EXTRAS.get((exc.name or "").split(".")[0])
        if extra is None:
            raise
        print(
            f"error: {exc.name} is not installed; it comes with the '{extra}' extra: "
            f"pip install -e '.[{extra}]' in a clone (README, 'Install')",
            file=sys.stderr,
        )
        return 2
    except BrokenPipeError:  # `connector-envs graph ops chair | head`: the reader left, nothing is wrong
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except (ConnectorEnvsError, FileNotFoundError, KeyError, ValueError) as exc:
        print(f"error: {exc.args[0] if isinstance(exc, KeyError) and exc.args else exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
