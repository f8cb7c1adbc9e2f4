"""What the ``leaderboard`` and ``evaluate`` commands decide beside running the protocol: a run's time
estimate, a trained policy's evaluation plan (its name, its output folder, its training checked against
the request), and the report files written after the run (the paired comparison, the reference run)."""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..protocol import PAPER, Protocol
from ..registry import TASK_INFO, operation_count
from ..strategies.names import policy_name

#: Seconds of one trial per worker, on average over the protocol's operations (make run in a fresh clone, 2
#: workers, a confined process per trial: 1 060 trials in 416 s; before that isolation 0.41); for the plan's
#: estimate only.
SECONDS_PER_TRIAL = 0.78
#: Seconds of one assembly-track trial per worker, per task (the scripted strategies at the paper level, 2
#: workers: the whole scene is simulated, ~4-7 ms a step); for the plan's estimate only.
ASSEMBLY_SECONDS = {"chair": 25.0, "shoe_shelf": 20.0, "plane": 4.0, "lego_figure": 2.0}


def planned_trials(
    tasks: Sequence[str], strategies: Sequence[str], trials: int, assembly: bool = False
) -> int:
    """How many trials a run of ``trials`` per operation (per task on the assembly track) holds."""
    if assembly:
        return len(tasks) * len(strategies) * trials
    return sum(operation_count(t) for t in tasks) * len(strategies) * trials


def estimated_minutes(trials: int, tasks: Sequence[str], assembly: bool, workers: int) -> float:
    """Minutes ``trials`` trials of ``tasks`` take on ``workers`` workers, about (the plan's estimate)."""
    seconds = sum(ASSEMBLY_SECONDS.get(t, 30.0) for t in tasks) / len(tasks)
    return trials * (seconds if assembly else SECONDS_PER_TRIAL) / max(workers, 1) / 60


def variant(protocol: Protocol) -> str:
    """An evaluation folder's suffix: none for the paper's protocol, ``-5mm`` for the paper's at another
    perturbation (the sensitivity study's folders), else ``-<protocol hash>``."""
    changed = protocol.changes(PAPER)
    if not changed:
        return ""
    if set(changed) == {"perturbation"}:
        return f"-{protocol.perturbation * 1000:g}mm"
    return f"-{protocol.sha}"


@dataclass(frozen=True)
class EvaluationPlan:
    """A trained policy's evaluation under the protocol.

    Attributes:
        strategy: The policy's leaderboard name (``policy:REFERENCE``).
        model: The saved model it resolves to.
        name: The evaluation's name in its default folder (a shipped policy's name, else its run's).
        out: The output folder.
        notes: What the user should know before it runs (no run config to check; another protocol than the
            one it trained under).
    """

    strategy: str
    model: Path
    name: str
    out: Path
    notes: tuple[str, ...]


def plan_evaluation(
    policy: str,
    task: str,
    operation: int,
    protocol: Protocol,
    out: str | Path | None = None,
    allow_mismatch: bool = False,
) -> EvaluationPlan:
    """The evaluation of saved policy ``policy`` (a path or a shipped policy's name) on shipped ``task``'s
    ``operation`` under ``protocol``, into ``out`` (default ``out/evaluate/<name>/<task>-op<k>[variant]``).

    Raises:
        ValueError: ``task`` is not a shipped task, or the policy's run trained it on another env or
            operation (unless ``allow_mismatch``).
        FileNotFoundError: ``policy`` names neither a file nor a shipped policy.
    """
    from ..strategies.policy_files import run_config, trained_protocol
    from ..strategies.shipped import resolve_policy, shipped_policies

    if task not in TASK_INFO:
        raise ValueError(f"evaluate runs a shipped task; got {task!r}")
    model = resolve_policy(policy)
    run, config = run_config(model)
    trained = (config.get("env"), config.get("operation"))
    asked = (TASK_INFO[task].env_id, operation)
    notes = []
    if run is None:
        notes.append(f"no config.yml beside {model}: cannot check what it was trained on")
    elif trained != asked and not allow_mismatch:
        raise ValueError(
            f"{model} was trained on {trained[0]} operation {trained[1]} ({run / 'config.yml'}), not "
            f"{asked[0]} operation {asked[1]}; pass --allow-mismatch to run it there anyway"
        )
    name = (
        policy
        if policy in shipped_policies() and not Path(policy).is_file()
        else (run.name if run is not None else model.stem)
        + ("" if model.name == "model.zip" else f"-{model.stem}")
    )
    if run is not None:
        trained_under = trained_protocol(config)
        differ = trained_under.differences(protocol)
        if differ:  # a variant can be what the user wants (e.g. a policy trained at 3 mm tried at 5 mm)
            notes.append(
                f"{model} was trained under protocol {trained_under.name}, evaluated under "
                f"{protocol.name}; they differ in {'; '.join(differ)} (trained: evaluated)"
            )
    folder = Path(out) if out else Path("out/evaluate") / name / f"{task}-op{operation}{variant(protocol)}"
    return EvaluationPlan(policy_name(policy), model, name, folder, tuple(notes))


def paired_report(
    out: Path, policy: str, others: Sequence[str], task: str, operation: int, protocol_sha: str
) -> str:
    """The policy against each compared strategy on the same trials of ``out/trials.jsonl`` (exact
    McNemar), also written to ``out/paired.md`` and ``out/paired.json``."""
    from .paired import paired_comparison, paired_markdown
    from .records import is_current, load_records, model_fingerprint

    versions = {n: model_fingerprint(n) for n in [policy, *others]}
    records = [
        r
        for r in load_records(out / "trials.jsonl")
        if r.strategy in versions
        and is_current(r, versions)
        and (r.task, r.operation, r.protocol_id) == (task, operation, protocol_sha)
    ]
    comparisons = [paired_comparison(records, policy, other) for other in others]
    text = paired_markdown(comparisons)
    (out / "paired.md").write_text(text)
    (out / "paired.json").write_text(json.dumps([c.as_dict() for c in comparisons], indent=1) + "\n")
    return "Paired on the same trials (same hidden offsets):\n\n" + text


def against_reference(board: dict[str, Any], reference: Path, out: Path) -> str:
    """This run beside a reference run's tables (``reference/leaderboard.json``), also written to
    ``out/against_reference.md``.

    Raises:
        FileNotFoundError: no ``leaderboard.json`` in ``reference``.
    """
    from .report import reference_markdown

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
    return text
