"""The resumable store of trial records (``trials.jsonl``): repair after an interruption, copy records
from other runs."""

from __future__ import annotations

import json
import warnings
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from dataclasses import asdict
from pathlib import Path

from .records import TrialKey, TrialRecord, is_current, load_records, parse_records, read_lines


def repair(path: Path) -> list[TrialRecord]:
    """Load the records of ``path`` (:func:`load_records`) and make appending safe: a line that is no JSON
    object at all (cut short by an interruption, or not UTF-8) is removed (its trial runs again); every
    other line is kept as it was, so a record with fields this version does not know survives. The file
    ends with a newline."""
    if not path.exists():
        return []
    lines = read_lines(path)
    problems: list[str] = []
    records = parse_records(lines, problems)
    if problems:  # say which lines do not count, and why (their trials run again)
        shown = "; ".join(problems[:5]) + (f"; and {len(problems) - 5} more" if len(problems) > 5 else "")
        warnings.warn(
            f"{path}: {len(problems)} lines are not trial records and do not count: {shown}", stacklevel=2
        )
    kept = [ln for ln in lines if _is_object(ln)]
    if len(kept) != len(lines):
        tmp = path.with_suffix(".tmp")
        tmp.write_text("".join(ln + "\n" for ln in kept))
        tmp.replace(path)
    elif path.stat().st_size and not path.read_bytes().endswith(b"\n"):
        with path.open("a") as f:
            f.write("\n")
    return records


def _is_object(line: str) -> bool:
    try:
        return isinstance(json.loads(line), dict)
    except json.JSONDecodeError:
        return False


@contextmanager
def exclusive(folder: Path) -> Iterator[None]:
    """Hold ``folder``'s lock while a run writes there; a second run into the same folder fails at once
    instead of writing every trial twice."""
    import fcntl

    with (folder / ".lock").open("w") as f:
        try:
            fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise RuntimeError(
                f"another leaderboard run is writing to {folder}; wait for it or pick another --out"
            ) from None
        yield


def copy_records(
    sources: Sequence[Path], path: Path, keys: set[TrialKey], perturbation: float, models: dict[str, str]
) -> list[TrialRecord]:
    """Append to ``path`` the records of ``keys`` found in ``sources`` (the first one found of each) that
    were made by the same models (``models``: strategy -> current fingerprint) on this simulation."""
    copied: dict[TrialKey, TrialRecord] = {}
    for source in sources:
        for r in load_records(Path(source)):
            if (
                r.key in keys
                and r.key not in copied
                and r.perturbation == perturbation
                and is_current(r, models)
            ):
                copied[r.key] = r
    if copied:
        with path.open("a") as sink:
            sink.writelines(json.dumps(asdict(r)) + "\n" for r in copied.values())
    return list(copied.values())
