"""Trial records: one JSON line per trial, keyed by (task, operation, strategy, seed), each signed by the
runner (:mod:`~connector_envs.benchmark.signing`); a line that is not a well-formed, in-range, signed record
is never counted."""

from __future__ import annotations

import json
import math
import sys
from dataclasses import asdict, dataclass, fields
from functools import cache
from pathlib import Path

from ..protocol import PAPER, Protocol
from .signing import folder_key, signed_line, verified

#: The operation index of a trial of the assembly track: the task's whole assembly as one episode.
ASSEMBLY = -1


@dataclass(frozen=True)
class TrialKey:
    task: str
    operation: int
    strategy: str
    seed: int


@dataclass(kw_only=True)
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
    seal: str = ""  # the sealed run's secret's id (seeds.seal_id); "" for public seeds
    strategy_fault: str = ""  # why the strategy failed this trial (an exception, a bad action, a dead or
    # hung process, the wall-clock cap); such a trial is a failure, counted apart (`strategy_faults`)
    protocol: str = ""  # the protocol's name and hash (connector_envs.protocol); "" in a record made before
    protocol_sha: str = ""  # records carried them: the paper's protocol at the record's perturbation
    completed: int = -1  # the assembly track's operations completed in order (-1: a per-operation trial)

    @property
    def protocol_id(self) -> str:
        """The hash of the protocol this trial ran under (what runs, resumes and comparisons match on)."""
        return self.protocol_sha or _legacy_protocol_sha(self.perturbation)

    @property
    def key(self) -> TrialKey:
        return TrialKey(self.task, self.operation, self.strategy, self.seed)

    def line(self, key: bytes) -> str:
        """This record as a signed JSON line (no newline)."""
        return signed_line(asdict(self), key)


def protocol_of_record(record: TrialRecord, run_protocol: Protocol | None = None) -> Protocol:
    """The protocol to rerun ``record`` under: ``run_protocol`` (its run's, from ``settings.json``) when the
    hashes match, else the paper's at the record's perturbation (what every record made before protocols had
    names ran under).

    Raises:
        ValueError: neither matches the record's protocol hash (pass its run's protocol).
    """
    if run_protocol is not None and run_protocol.sha == record.protocol_id:
        return run_protocol
    if _legacy_protocol_sha(record.perturbation) == record.protocol_id:
        return PAPER.with_settings(perturbation=record.perturbation)
    raise ValueError(
        f"record of {record.key} ran under protocol {record.protocol or '?'} ({record.protocol_id}); pass its "
        "run's protocol (settings.json) to rerun it"
    )


#: Fields a record written before them may lack (their defaults apply).
_OPTIONAL = (
    "sim_fault",
    "model_sha",
    "sim_version",
    "seal",
    "strategy_fault",
    "protocol",
    "protocol_sha",
    "completed",
)


@cache
def _legacy_protocol_sha(perturbation: float) -> str:
    try:
        return PAPER.with_settings(perturbation=perturbation).sha
    except ValueError:  # out of the env's range: matches no protocol a run can have
        return f"invalid-{perturbation!r}"


#: The most steps a record may claim, the most operations of an assembly, and the longest text field.
MAX_STEPS = 10**6
MAX_OPERATIONS = 10**4
_MAX_TEXT = 4000


#: The JSON types each field must have (an int where a float is expected is fine, a bool is never an int).
_FIELD_TYPES: dict[str, tuple[type, ...]] = {
    f.name: {"str": (str,), "int": (int,), "bool": (bool,), "float": (float, int)}[str(f.type)]
    for f in fields(TrialRecord)
}


def check_record(line: str, key: bytes | None) -> tuple[TrialRecord | None, str]:
    """One JSON line as a record, or ``None`` and why not (for the warning that names the line): not JSON,
    a missing or ill-typed field, a value out of range (a non-finite error is allowed only in a faulted
    trial), or no valid ``mac`` under ``key`` (the folder's records key). Fields the record does not know are
    ignored (a newer writer's), not a reason to drop it."""
    try:
        data = json.loads(line)
    except (json.JSONDecodeError, ValueError, RecursionError):  # ValueError: an integer of 5 000 digits
        return None, "not JSON (cut short, or not UTF-8)"
    if not isinstance(data, dict):
        return None, f"a JSON {type(data).__name__}, not a record"
    values = {}
    for name, types in _FIELD_TYPES.items():
        if name not in data:
            if name in _OPTIONAL:  # written before these were recorded
                continue
            return None, f"no field {name!r}"
        value = data[name]
        if not isinstance(value, types) or (isinstance(value, bool) and bool not in types):
            return (
                None,
                f"field {name!r} is {str(value)[:40]!r}, not a {' or '.join(t.__name__ for t in types)}",
            )
        values[name] = value
    record = TrialRecord(**values)
    why = _out_of_range(record)
    if why:
        return None, why
    if not verified(data, key):
        return (
            None,
            "not signed by this folder's runner (no valid mac)" if key else "no records key to verify it",
        )
    return record, ""


def _out_of_range(r: TrialRecord) -> str:
    if not 0 <= r.steps <= MAX_STEPS:
        return f"steps {r.steps} outside 0-{MAX_STEPS}"
    if r.operation == ASSEMBLY:
        if not 0 <= r.completed <= MAX_OPERATIONS:
            return f"completed {r.completed} outside 0-{MAX_OPERATIONS}"
    elif r.operation < 0 or r.completed != -1:
        return f"operation {r.operation} with completed {r.completed}: neither an operation's trial nor the assembly's"
    for name in ("operation", "seed", "sim_version"):
        if abs(getattr(r, name)) >= 2**63:
            return f"{name} out of range"
    if not (math.isfinite(r.wall_time) and r.wall_time >= 0):
        return f"wall_time {r.wall_time!r} is not a duration"
    if not (math.isfinite(r.perturbation) and 0 < r.perturbation < 1):
        return f"perturbation {r.perturbation!r} outside (0, 1) m"
    faulted = bool(r.sim_fault or r.strategy_fault)
    for name in ("translation_error", "rotation_error"):
        value = getattr(r, name)
        if math.isnan(value) or value < 0 or (math.isinf(value) and not faulted):
            return f"{name} {value!r} is not an error (non-finite only in a faulted trial)"
    if r.success and faulted:
        return "a faulted trial cannot be a success"
    text = (
        "task",
        "strategy",
        "operation_type",
        "sim_fault",
        "model_sha",
        "seal",
        "strategy_fault",
        "protocol",
    )
    for name in text:
        if len(getattr(r, name)) > _MAX_TEXT:
            return f"field {name!r} longer than {_MAX_TEXT} characters"
    if r.protocol_sha and not (len(r.protocol_sha) == 12 and set(r.protocol_sha) <= set("0123456789abcdef")):
        return f"protocol_sha {r.protocol_sha[:40]!r} is not a protocol's hash"
    return ""


#: The largest ``trials.jsonl`` read (a full protocol's is ~10 MB).
MAX_RECORDS_BYTES = 2**30


def read_lines(path: Path) -> list[str]:
    """The file's non-empty lines; a line that is not UTF-8 comes back empty-handed as ``""``.

    Raises:
        ValueError: ``path`` is not a regular file, or larger than :data:`MAX_RECORDS_BYTES`.
    """
    if not path.is_file() or path.stat().st_size > MAX_RECORDS_BYTES:
        raise ValueError(f"{path} is not a records file (a regular file under {MAX_RECORDS_BYTES >> 20} MiB)")
    out = []
    for raw in path.read_bytes().splitlines():
        try:
            line = raw.decode("utf-8")
        except UnicodeDecodeError:
            line = ""
        if raw.strip():
            out.append(line)
    return out


def load_records(path: Path, problems: list[str] | None = None) -> list[TrialRecord]:
    """The valid records of a ``trials.jsonl``, the first of each (trial, protocol, model): a line cut short
    by an interruption, a line that is not UTF-8, not a well-typed in-range record or not signed with the
    folder's key is skipped (that trial runs again), and a duplicated trial counts once; ``problems`` (when
    given) collects ``line N: why`` for each skipped line."""
    if not path.exists():
        return []
    return parse_records(read_lines(path), folder_key(path), problems)


def parse_records(
    lines: list[str], key: bytes | None, problems: list[str] | None = None
) -> list[TrialRecord]:
    """The valid records among JSON lines (signed with ``key``), the first of each (trial, protocol,
    model, simulation, seal: a trial under another seal is another trial); ``problems`` (when given)
    collects ``line N: why`` for each line that is no record."""
    out, seen = [], set()
    for n, line in enumerate(lines, 1):
        record, why = check_record(line, key)
        if record is None and problems is not None:
            problems.append(f"line {n}: {why}")
        version = (
            (record.key, record.protocol_id, record.model_sha, record.sim_version, record.seal)
            if record
            else None
        )
        if record is None or version in seen:
            continue
        seen.add(version)
        out.append(record)
    return out


#: The simulation's version, in every record (``sim_version``): bump it with any change of physics,
#: geometry, assets or protocol that changes trial outcomes, so that a resumed or reused leaderboard reruns
#: the trials instead of counting another simulation's. 1: the paper-reproduction release; 2: the fixed
#: simulation (connector physics, legal starts, hidden offset on the fixed component, fault detection);
#: 3: a screw's thread catches only when its tip is pressed into the pilot hole's lip (contact and force;
#: before, within 0.5 mm of the mouth without touching anything). A trial's version is that of the last
#: change to what it simulates (:func:`simulation_version`).
SIMULATION_VERSION = 3
#: Versions that changed one operation type only, and the last version before it that changed the rest:
#: version 3 changed screw fastening alone (a scene that fastens no screw builds the same model as in 2 and
#: runs the same trials bit for bit), so a dowel or mortise-tenon trial is still version 2.
_LAST_CHANGE = {"screw": 3}
_LAST_CHANGE_OF_THE_REST = 2


def _fastens_screws(task: str) -> bool:
    from ..registry import shipped_operations

    return any(op.stage == "fastening" for op in shipped_operations(task))


def simulation_version(task: str, operation_type: str) -> int:
    """The simulation version of a trial of ``operation_type`` (``"assembly"``: the whole task) on ``task``:
    the last version that changed what such a trial simulates."""
    if operation_type == "assembly":
        types = {"screw"} if _fastens_screws(task) else set()
    else:
        types = {operation_type}
    return max([_LAST_CHANGE_OF_THE_REST, *(_LAST_CHANGE.get(t, 0) for t in types)])


def is_current(record: TrialRecord, fingerprints: dict[str, str] | None = None) -> bool:
    """Whether ``record`` was made by this simulation and by the strategy as it is now (its fingerprint in
    ``fingerprints``, strategy -> :func:`model_fingerprint`, computed here when not given)."""
    want = fingerprints[record.strategy] if fingerprints and record.strategy in fingerprints else None
    if want is None:
        want = model_fingerprint(record.strategy)
    return (
        record.sim_version == simulation_version(record.task, record.operation_type)
        and record.model_sha == want
    )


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
    key = folder_key(path)
    for line in read_lines(path):
        record, _ = check_record(line, key)
        if record is not None and record.strategy not in fingerprints:
            fingerprints[record.strategy] = model_fingerprint(record.strategy)
        version = (record.key, record.protocol_id, record.seal) if record else None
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
    ``scripted-N`` with N its class's ``version`` (:mod:`~connector_envs.strategies.search`), for your own
    ``py:module:Class`` ``py-`` and the hash of its source (:func:`source_fingerprint`). A residual policy's
    also names its base strategy's version (``<sha>+grid-4``): its actions are the base's plus the network's,
    so a changed base is a changed policy. A retrained model at the same path, a changed scripted strategy
    (or residual base) or changed code gets a new one, so the old records are not taken for its own (they
    are rerun, and kept in the file)."""
    from ..strategies.names import PY_PREFIX, UnknownStrategyError, parse_strategy_name
    from ..strategies.search import STRATEGIES

    try:
        parsed = parse_strategy_name(strategy)
    except UnknownStrategyError:
        if strategy.startswith(PY_PREFIX):  # a malformed py: name is an error (as it always was)
            raise
        return ""
    if parsed.kind == "builtin":
        return f"scripted-{STRATEGIES[strategy].version}"
    if parsed.kind == "py":
        return "py-" + source_fingerprint(parsed.module)
    from ..strategies.shipped import resolve_policy

    try:
        path = resolve_policy(parsed.target)
    except FileNotFoundError:
        return ""
    stat = path.stat()
    sha = _file_sha(str(path.resolve()), stat.st_mtime_ns, stat.st_size)
    base = _residual_base(path)
    return f"{sha}+{base}-{STRATEGIES[base].version}" if base in STRATEGIES else sha


def _residual_base(model: Path) -> str | None:
    """The scripted strategy a saved policy corrects (its run's ``config.yml``: ``inputs.residual``), or None;
    the config is parsed once per version of it (every trial of a policy asks)."""
    from ..strategies.policy_files import run_folder

    folder = run_folder(model)
    if folder is None:
        return None
    config = folder / "config.yml"
    return _config_residual(str(config.resolve()), config.stat().st_mtime_ns)


@cache
def _config_residual(config: str, mtime_ns: int) -> str | None:
    import yaml

    saved = yaml.safe_load(Path(config).read_text()) or {}
    return (saved.get("inputs") or {}).get("residual")


@cache
def _file_sha(path: str, mtime_ns: int, size: int) -> str:
    """Hashed once per file version (every trial of a policy records it), read in chunks (a model may be
    large)."""
    import hashlib

    digest = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            digest.update(chunk)
    return digest.hexdigest()[:16]


#: The most source a ``py:`` strategy's fingerprint reads (files, bytes).
_MAX_SOURCE_FILES, _MAX_SOURCE_BYTES = 5000, 256 << 20


def source_fingerprint(module: str) -> str:
    """The first 16 hex digits of a sha256 over the source of the top-level package that ``module`` lives in
    (every ``.py`` file under it, by relative path and content), or of the module's file when it is a
    top-level module. Found on ``sys.path`` without importing anything (importing runs the submitter's code
    in the runner's process). ``"missing"`` when no such source is found.

    Raises:
        ValueError: the package is larger than the fingerprint reads (5 000 files, 256 MiB).
    """
    import hashlib

    top = module.split(".")[0]
    for entry in sys.path:
        base = Path(entry or ".")
        package, single = base / top, base / f"{top}.py"
        if (package / "__init__.py").is_file() or (package.is_dir() and not single.is_file()):
            files = sorted(p for p in package.rglob("*.py") if p.is_file())  # a package, or a namespace one
        elif single.is_file():
            files = [single]
        else:
            continue
        stats = [p.stat() for p in files]
        if len(files) > _MAX_SOURCE_FILES or sum(st.st_size for st in stats) > _MAX_SOURCE_BYTES:
            raise ValueError(f"{package}: too much source to fingerprint ({len(files)} files)")
        digest = hashlib.sha256()
        for p, st in zip(files, stats, strict=True):  # each file hashed once per version (every trial asks)
            digest.update(
                f"{p.relative_to(base)}\0{_file_sha(str(p.resolve()), st.st_mtime_ns, st.st_size)}\0".encode()
            )
        return digest.hexdigest()[:16]
    return "missing"
