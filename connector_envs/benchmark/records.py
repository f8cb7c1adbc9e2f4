"""Trial records: one JSON line per trial, keyed by (task, operation, strategy, seed)."""

from __future__ import annotations

import json
from dataclasses import dataclass, fields
from functools import cache
from pathlib import Path


@dataclass(frozen=True)
class TrialKey:
    task: str
    operation: int
    strategy: str
    seed: int


@dataclass
class TrialRecord:
    """One trial's outcome from the ground truth. ``sim_fault`` is the reason the simulation was found
    unphysical (:mod:`connector_envs.faults`), ``""`` for a valid trial: a faulted trial counts neither as
    a success nor as a failure."""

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
    sim_fault: str = ""
    model_sha: str = ""  # the strategy's version: a saved model's fingerprint, or the scripted strategies'
    # version (model_fingerprint)
    sim_version: int = 0  # the simulation's version (SIMULATION_VERSION); 0: made before records carried it

    @property
    def key(self) -> TrialKey:
        return TrialKey(self.task, self.operation, self.strategy, self.seed)


#: The JSON types each field must have (an int where a float is expected is fine, a bool is never an int).
_FIELD_TYPES: dict[str, tuple[type, ...]] = {
    f.name: {"str": (str,), "int": (int,), "bool": (bool,), "float": (float, int)}[str(f.type)]
    for f in fields(TrialRecord)
}


def parse_record(line: str) -> TrialRecord | None:
    """One JSON line as a record, or None when it is not a complete record with well-typed fields. Fields
    the record does not know are ignored (a newer writer's), not a reason to drop it."""
    return check_record(line)[0]


def check_record(line: str) -> tuple[TrialRecord | None, str]:
    """:func:`parse_record` and, when there is no record, why (for the warning that names the line)."""
    try:
        data = json.loads(line)
    except json.JSONDecodeError:
        return None, "not JSON (cut short, or not UTF-8)"
    if not isinstance(data, dict):
        return None, f"a JSON {type(data).__name__}, not a record"
    values = {}
    for name, types in _FIELD_TYPES.items():
        if name not in data:
            if name in ("sim_fault", "model_sha", "sim_version"):  # written before these were recorded
                continue
            return None, f"no field {name!r}"
        value = data[name]
        if not isinstance(value, types) or (isinstance(value, bool) and bool not in types):
            return None, f"field {name!r} is {value!r}, not a {' or '.join(t.__name__ for t in types)}"
        values[name] = value
    return TrialRecord(**values), ""


def read_lines(path: Path) -> list[str]:
    """The file's non-empty lines; a line that is not UTF-8 comes back empty-handed as ``""``."""
    out = []
    for raw in path.read_bytes().splitlines():
        try:
            line = raw.decode("utf-8")
        except UnicodeDecodeError:
            line = ""
        if raw.strip():
            out.append(line)
    return out


def load_records(path: Path) -> list[TrialRecord]:
    """The valid records of a ``trials.jsonl``, the first of each (trial, perturbation, model): a line cut short
    by an interruption, a line that is not UTF-8 or not a well-typed record is skipped (that trial runs
    again), and a duplicated trial counts once."""
    return parse_records(read_lines(path)) if path.exists() else []


def parse_records(lines: list[str], problems: list[str] | None = None) -> list[TrialRecord]:
    """The valid records among JSON lines, the first of each (trial, perturbation, model, simulation);
    ``problems`` (when given) collects ``line N: why`` for each line that is no record."""
    out, seen = [], set()
    for n, line in enumerate(lines, 1):
        record, why = check_record(line)
        if record is None and problems is not None:
            problems.append(f"line {n}: {why}")
        version = (record.key, record.perturbation, record.model_sha, record.sim_version) if record else None
        if record is None or version in seen:
            continue
        seen.add(version)
        out.append(record)
    return out


#: The simulation's version, in every record (``sim_version``): bump it with any change of physics,
#: geometry, assets or protocol that changes trial outcomes, so that a resumed or reused leaderboard reruns
#: the trials instead of counting another simulation's. 1: the paper-reproduction release; 2: the fixed
#: simulation (connector physics, legal starts, hidden offset on the fixed component, fault detection).
SIMULATION_VERSION = 2


def is_current(record: TrialRecord, fingerprints: dict[str, str] | None = None) -> bool:
    """Whether ``record`` was made by this simulation and by the strategy as it is now (its fingerprint in
    ``fingerprints``, strategy -> :func:`model_fingerprint`, computed here when not given)."""
    want = fingerprints[record.strategy] if fingerprints and record.strategy in fingerprints else None
    if want is None:
        want = model_fingerprint(record.strategy)
    return record.sim_version == SIMULATION_VERSION and record.model_sha == want


def compact_records(path: Path) -> tuple[int, int]:
    """Keep in ``path`` (a ``trials.jsonl``) only the current records (:func:`is_current`), each trial once,
    and move every other line (records of an older simulation or strategy version, duplicates, lines that
    are no record) to ``trials.stale.jsonl`` beside it (appended: nothing is lost). Returns (kept, moved).

    Raises:
        FileNotFoundError: no file at ``path``.
    """
    if not path.is_file():
        raise FileNotFoundError(f"no trial records at {path}")
    kept, moved, seen = [], [], set()
    fingerprints: dict[str, str] = {}
    for line in read_lines(path):
        record, _ = check_record(line)
        if record is not None and record.strategy not in fingerprints:
            fingerprints[record.strategy] = model_fingerprint(record.strategy)
        version = (record.key, record.perturbation) if record else None
        if record is not None and version not in seen and is_current(record, fingerprints):
            seen.add(version)
            kept.append(line)
        else:
            moved.append(line)
    if moved:
        with path.with_name("trials.stale.jsonl").open("a", encoding="utf-8") as stale:
            stale.write("".join(f"{line}\n" for line in moved))
        tmp = path.with_suffix(".compact.tmp")
        tmp.write_text("".join(f"{line}\n" for line in kept), encoding="utf-8")
        tmp.replace(path)  # atomic: an interruption leaves the old file or the new one
    return len(kept), len(moved)


def model_fingerprint(strategy: str) -> str:
    """Which version of a strategy made a record: for ``policy:PATH`` (or a shipped policy's name) the first
    16 hex digits of the sha256 of its saved model (``""`` for a missing file), for a scripted strategy
    ``scripted-N`` with N its class's ``version`` (:mod:`~connector_envs.strategies.search`), ``""`` for your own
    ``py:`` class. A retrained model at the same path, or a changed scripted strategy, gets a new one, so
    the old records are not taken for its own (they are rerun, and kept in the file)."""
    from ..strategies.search import STRATEGIES

    if strategy in STRATEGIES:
        return f"scripted-{STRATEGIES[strategy].version}"
    if not strategy.startswith("policy:"):
        return ""
    from ..strategies.shipped import resolve_policy

    try:
        path = resolve_policy(strategy.removeprefix("policy:"))
    except FileNotFoundError:
        return ""
    stat = path.stat()
    return _file_sha(str(path.resolve()), stat.st_mtime_ns, stat.st_size)


@cache
def _file_sha(path: str, mtime_ns: int, size: int) -> str:
    """Hashed once per file version (every trial of a policy records it)."""
    import hashlib

    return hashlib.sha256(Path(path).read_bytes()).hexdigest()[:16]
