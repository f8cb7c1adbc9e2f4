"""The one table of shipped tasks: name, title, Gymnasium id, material, and the step budgets, which are
computed from each task's graph (one budget per connection operation)."""

from __future__ import annotations

import os
from collections.abc import Iterable
from dataclasses import dataclass
from functools import cache
from pathlib import Path

from .errors import ConnectorEnvsError
from .graph import Operation, load_graph
from .resources import graphs_dir

#: Step budgets per operation, at the default 20 Hz control.
INSERTION_BUDGET = 400
SCREW_BUDGET = 600


@dataclass(frozen=True)
class TaskInfo:
    """A shipped task. ``title`` is its name in tables; ``material`` sets the parts' look (``wood`` /
    ``abs``); ``builder`` is the module of :mod:`connector_envs.tasks` that generates its assets."""

    name: str
    title: str
    env_id: str
    material: str
    builder: str


#: The benchmark tasks of Table 2, in the paper's order.
TASK_INFO: dict[str, TaskInfo] = {
    t.name: t
    for t in (
        TaskInfo("chair", "Chair", "Connector/Chair-v0", "wood", "chair"),
        TaskInfo("shoe_shelf", "Shoe Shelf", "Connector/ShoeShelf-v0", "wood", "shoe_shelf"),
        TaskInfo("plane", "Plane", "Connector/Plane-v0", "wood", "plane"),
        TaskInfo("lego_figure", "LEGO Figure", "Connector/LegoFigure-v0", "abs", "lego_figure"),
    )
}
TASKS: tuple[str, ...] = tuple(TASK_INFO)
TITLES: dict[str, str] = {t.name: t.title for t in TASK_INFO.values()}
#: Gymnasium id -> task name.
ENV_IDS: dict[str, str] = {t.env_id: t.name for t in TASK_INFO.values()}
#: Gymnasium id -> task name of the Franka Panda embodiment (``robot="panda"``; the ``arm`` extra).
PANDA_ENV_IDS: dict[str, str] = {t.env_id.replace("-v0", "-Panda-v0"): t.name for t in TASK_INFO.values()}


class UnknownTaskError(ConnectorEnvsError, KeyError, ValueError):
    """A task name that is not shipped (nor, where one may be given, a task folder); the message lists the
    valid names. A ``KeyError`` and a ``ValueError``, as the checks it replaces raised."""

    def __str__(self) -> str:
        return str(self.args[0]) if self.args else ""


def task_name(
    value: str | os.PathLike[str], env_ids: bool = True, folders: bool = True, arm_ids: bool = False
) -> str:
    """The task ``value`` names: a shipped task by its name (or, with ``env_ids``, its Gymnasium id; with
    ``arm_ids`` too, for a caller that then builds the arm's scene, its ``-Panda-v0`` id), or (with
    ``folders``) a task folder, returned as it is.

    Raises:
        UnknownTaskError: none of these (the message lists the valid names).
    """
    ids = {**ENV_IDS, **(PANDA_ENV_IDS if arm_ids else {})}
    name = ids.get(str(value), str(value)) if env_ids else str(value)
    if name in TASKS or (folders and Path(name).is_dir()):
        return name
    valid = ", ".join(TASKS) + (f", their Gymnasium ids ({', '.join(ids)})" if env_ids else "")
    raise UnknownTaskError(
        f"unknown task {str(value)!r}; valid tasks: {valid}" + (" or a task folder" if folders else "")
    )


def check_tasks(names: Iterable[str]) -> None:
    """Check that every name is a shipped task's.

    Raises:
        UnknownTaskError: some are not (the message names them and lists the valid ones).
    """
    bad = [t for t in names if t not in TASKS]
    if bad:
        raise UnknownTaskError(f"unknown tasks {bad}; valid tasks: {', '.join(TASKS)}")


def operation_budget(
    op: Operation, insertion_budget: int = INSERTION_BUDGET, screw_budget: int = SCREW_BUDGET
) -> int:
    """Steps an operation may take: screws are driven (``fastening``), everything else is inserted."""
    return screw_budget if op.stage == "fastening" else insertion_budget


@cache
def shipped_operations(task: str) -> tuple[Operation, ...]:
    """The connection operations of a shipped task, from its graph (read once per process)."""
    return tuple(load_graph(graphs_dir() / f"{task}.json").operations())


def operation_count(task: str) -> int:
    """How many connection operations a shipped task has."""
    return len(shipped_operations(task))


@cache
def operation_descriptions(task: str) -> tuple[str, ...]:
    """Each operation of a shipped task in one line (``op 7: insert hips +2 onto torso (MT)``)."""
    from .graph.model import describe_operation

    return tuple(describe_operation(op) for op in shipped_operations(task))
