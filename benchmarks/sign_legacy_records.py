"""One-off: sign the trial records committed before records were signed (every ``trials.jsonl`` under
``baselines/`` and ``benchmarks/reference_trials.jsonl``), each folder with a new key of its own
(``.records.key``, committed beside them).

These records were written by the runner in earlier sessions and committed; they are trusted as the
repository's history is, and reproducible with ``benchmarks/reproduce_records.py`` (public seeds). Lines
that are not well-typed records are left as they were (they never counted). Made with:

    python benchmarks/sign_legacy_records.py

Refuses a file that already holds a signed line (run it once).
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from connector_envs.benchmark.records import _FIELD_TYPES, _OPTIONAL  # noqa: E402
from connector_envs.benchmark.signing import folder_key, signed_line  # noqa: E402


def _is_record(data: object) -> bool:
    if not isinstance(data, dict):
        return False
    for name, types in _FIELD_TYPES.items():
        if name not in data:
            if name in _OPTIONAL:
                continue
            return False
        if not isinstance(data[name], types) or (isinstance(data[name], bool) and bool not in types):
            return False
    return True


def main() -> int:
    tracked = subprocess.run(
        ["git", "ls-files", "baselines", "benchmarks/reference_trials.jsonl"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        check=True,
    ).stdout.split()
    files = [ROOT / f for f in tracked if f.endswith("trials.jsonl") and not f.endswith("stale.jsonl")]
    for path in files:
        lines = path.read_text().splitlines()
        if any('"mac"' in ln for ln in lines):
            raise SystemExit(f"{path} already holds signed lines")
        key = folder_key(path, create=True)
        assert key is not None
        out, signed = [], 0
        for ln in lines:
            try:
                data = json.loads(ln)
            except ValueError:
                out.append(ln)
                continue
            if _is_record(data):
                out.append(signed_line(data, key))
                signed += 1
            else:
                out.append(ln)
        path.write_text("".join(f"{ln}\n" for ln in out))
        print(f"{path.relative_to(ROOT)}: {signed} of {len(lines)} lines signed")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
