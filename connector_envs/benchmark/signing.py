"""Records only the runner wrote: every line of a ``trials.jsonl`` carries ``mac``, an HMAC-SHA256 of the
record's other fields under the key of the folder it lives in (``.records.key`` beside it, made by the first
run there, mode 0600).

A line whose ``mac`` is missing or wrong is not counted, and the loader says how many were rejected. The key
is what separates the runner from the strategy under evaluation: a strategy's process runs without read
access to it (another uid when the runner is root; :mod:`connector_envs.strategies.sandbox`), and also
without write access to the run folder where the OS allows it. The key authenticates records against the
strategies of a run, not against whoever holds the folder: a committed folder's key is committed with its
records, and those are trusted as the repository's history is (reproduce them with
``benchmarks/reproduce_records.py``).
"""

from __future__ import annotations

import hashlib
import hmac
import json
import os
from pathlib import Path
from typing import Any

#: The key file of a folder of records.
KEY_FILE = ".records.key"
_KEY_BYTES = 32


def key_path(records: Path) -> Path:
    """The key file that authenticates ``records`` (a ``trials.jsonl``): ``.records.key`` beside it."""
    return records.parent / KEY_FILE


def folder_key(records: Path, create: bool = False) -> bytes | None:
    """The key of ``records``' folder; made (OS entropy, mode 0600) when ``create`` and there is none.
    ``None`` when there is none and ``create`` is False.

    Raises:
        ValueError: the key file is not a key (wrong size, or not a regular file).
    """
    path = key_path(records)
    if not path.exists():
        if not create:
            return None
        path.parent.mkdir(parents=True, exist_ok=True)
        fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
        with os.fdopen(fd, "w") as f:
            f.write(os.urandom(_KEY_BYTES).hex() + "\n")
    if not path.is_file() or path.stat().st_size > 4 * _KEY_BYTES:
        raise ValueError(f"{path} is not a records key (a file of {2 * _KEY_BYTES} hex digits)")
    text = path.read_text().strip()
    try:
        key = bytes.fromhex(text)
    except ValueError:
        key = b""
    if len(key) != _KEY_BYTES:
        raise ValueError(f"{path} is not a records key (a file of {2 * _KEY_BYTES} hex digits)")
    try:
        os.chmod(path, 0o600)  # a fresh clone checks it out 0644
    except OSError:
        pass
    return key


def _message(data: dict[str, Any]) -> bytes:
    body = {k: v for k, v in data.items() if k != "mac"}
    return json.dumps(body, sort_keys=True, separators=(",", ":"), allow_nan=True).encode()


def mac(data: dict[str, Any], key: bytes) -> str:
    """The ``mac`` of a record's fields (every field but ``mac``, whatever their order in the line)."""
    return hmac.new(key, _message(data), hashlib.sha256).hexdigest()[:32]


def signed_line(data: dict[str, Any], key: bytes) -> str:
    """``data`` as one JSON line with its ``mac``."""
    return json.dumps({**{k: v for k, v in data.items() if k != "mac"}, "mac": mac(data, key)})


def verified(data: dict[str, Any], key: bytes | None) -> bool:
    """Whether ``data`` carries the right ``mac`` under ``key`` (never, without a key)."""
    given = data.get("mac")
    return key is not None and isinstance(given, str) and hmac.compare_digest(given, mac(data, key))
