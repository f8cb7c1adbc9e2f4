"""Memory per env (#31 item 5): what one more env of a task costs once the first is made.

For each task (and the Panda at the chair), in a fresh process: the resident memory (RSS) after the
package is imported, after one env is made and reset (which also loads what every env of the task shares:
meshes, the compiled scene), and after ``--envs`` more (each reset); the cost of one more env is the last
step's growth over ``--envs``. Beside it, MuJoCo's own buffers of one env (``MjModel.nbuffer`` +
``MjData.nbuffer``: the arena and stack MuJoCo allocates for the scene). Run from the repository root::

    python benchmarks/env_memory.py [--envs 8] [--write docs/benchmarks.md]
"""

from __future__ import annotations

import argparse
import json
import platform
import subprocess
import sys
from pathlib import Path

from docsection import write_section

WORKLOADS = (
    ("chair", "floating"),
    ("shoe_shelf", "floating"),
    ("plane", "floating"),
    ("lego_figure", "floating"),
)
WORKLOADS += (("chair", "panda"),)
MIB = 1 << 20

_PROBE = """
import json, sys
def rss():
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * {page}
task, robot, n = sys.argv[1], sys.argv[2], int(sys.argv[3])
from connector_envs.env import AssemblyEnv
imported = rss()
first = AssemblyEnv(task, operation=0, robot=robot)
first.reset(seed=0)
one = rss()
more = [AssemblyEnv(task, operation=0, robot=robot) for _ in range(n)]
for k, env in enumerate(more):
    env.reset(seed=k + 1)
print(json.dumps({{"imported": imported, "one": one, "more": rss(), "mujoco": first.model.nbuffer + first.data.nbuffer}}))
"""


def probe(task: str, robot: str, envs: int) -> dict[str, float]:
    """One fresh process's measurements (bytes)."""
    import resource

    code = _PROBE.format(page=resource.getpagesize())
    out = subprocess.run(
        [sys.executable, "-c", code, task, robot, str(envs)], capture_output=True, text=True, check=True
    )
    return json.loads(out.stdout.strip().splitlines()[-1])


def report(envs: int) -> str:
    lines = [
        f"{platform.machine()}, Python {platform.python_version()}; RSS from /proc/self/statm, "
        f"{envs} envs after the first.",
        "",
        "| task | robot | package imported | first env (MiB, with what the task's envs share) "
        "| each further env (MiB) | MuJoCo's buffers of one env (MiB) |",
        "|---|---|---|---|---|---|",
    ]
    for task, robot in WORKLOADS:
        m = probe(task, robot, envs)
        per = (m["more"] - m["one"]) / envs
        lines.append(
            f"| {task} | {robot} | {m['imported'] / MIB:.0f} | {(m['one'] - m['imported']) / MIB:.1f} | "
            f"{per / MIB:.1f} | {m['mujoco'] / MIB:.1f} |"
        )
        print(lines[-1], file=sys.stderr)
    return "\n".join(lines)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--envs", type=int, default=8, help="envs made after the first")
    ap.add_argument("--write", type=Path, help="replace the env-memory section of this file")
    args = ap.parse_args()
    text = f"Made by `python benchmarks/env_memory.py --envs {args.envs}`.\n\n" + report(args.envs)
    print(text)
    if args.write:
        write_section(args.write, "env-memory", text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
