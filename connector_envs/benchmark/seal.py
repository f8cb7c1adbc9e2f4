"""A sealed run's secret (:func:`~connector_envs.benchmark.seeds.new_secret`): where it is kept while the
run is not complete, and how it is revealed once it is.

While trials run, the secret lives in the runner's memory (non-dumpable:
:func:`~connector_envs.strategies.sandbox.protect_runner`) and, so that an interrupted run resumes with the
same secret (the trials of two strategies stay paired), in a 0600 file of the runner's state folder
(``$XDG_STATE_HOME/connector-envs/seals``, default ``~/.local/state/...``), never in the run folder, argv or
environment: a strategy's process can read none of them (another uid when the runner is root; Landlock's read
rules otherwise, which do not cover that folder). Once the run is complete, the secret is written into the
run's ``settings.json`` (``seals``: id -> hex) and the pending file removed: every trial can then be
reproduced. A revealed secret is spent: a later run into the same folder (more trials, another strategy)
draws a new one, and only trials of one seal are paired.

The pending file is the only copy of a secret that is not yet revealed, and it lives on the machine that ran
the trials: a run that has to continue elsewhere (another machine, a fresh container) is first brought to a
clean stop that reveals what it has run (``--time-limit``, or ``--reveal`` after an interruption); its
remaining trials then run under a new secret. Records under a seal that is neither revealed nor pending here
cannot be reproduced by anyone, so they are not counted (their trials run again).
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

from .seeds import SECRET_BYTES, new_secret, seal_id


def state_folder() -> Path:
    """Where pending secrets are kept (made 0700 on first use)."""
    base = os.environ.get("XDG_STATE_HOME") or str(Path.home() / ".local" / "state")
    return Path(base) / "connector-envs" / "seals"


def _pending(out: Path) -> Path:
    name = hashlib.sha256(str(out.resolve()).encode()).hexdigest()[:24]
    return state_folder() / f"{name}.secret"


def peek_pending(out: Path, spent: set[str]) -> bytes | None:
    """The pending secret of an earlier, interrupted run into ``out`` on this machine, or None (none, not a
    secret, or one whose id is in ``spent``: already revealed)."""
    path = _pending(out)
    if not path.is_file():
        return None
    try:
        secret = bytes.fromhex(path.read_text().strip())
    except ValueError:
        return None
    return secret if len(secret) == SECRET_BYTES and seal_id(secret) not in spent else None


def pending_secret(out: Path, spent: set[str]) -> bytes:
    """The secret of the run into ``out``: the pending one of an earlier, interrupted run, or a new one
    (stored as pending). A pending secret whose id is in ``spent`` (already revealed) is never reused."""
    secret = peek_pending(out, spent)
    if secret is not None:
        return secret
    secret, path = new_secret(), _pending(out)
    path.parent.mkdir(parents=True, exist_ok=True)
    os.chmod(path.parent, 0o700)
    tmp = path.with_suffix(".tmp")
    fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
    with os.fdopen(fd, "w") as f:
        f.write(secret.hex() + "\n")
    tmp.replace(path)
    return secret


def forget_pending(out: Path) -> None:
    """Remove the pending secret of ``out`` (after it was revealed)."""
    _pending(out).unlink(missing_ok=True)


def secrets_of(settings: dict) -> dict[str, bytes]:
    """The revealed secrets of a run's settings, by seal id (those that do not match their id are left out)."""
    out = {}
    for sid, text in (settings.get("seals") or {}).items():
        try:
            secret = bytes.fromhex(text)
        except (TypeError, ValueError):
            continue
        if len(secret) == SECRET_BYTES and seal_id(secret) == sid:
            out[sid] = secret
    return out
