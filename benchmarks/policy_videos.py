"""A GIF of the protocol's first trial (seed 10 000, the trial ``evaluate --video`` records) for every
shipped policy, at the bound it was trained at, into docs/rl_videos/NAME.gif: the operation's close
camera (``scene``) every other step, with the wrist force beside it; prints whether each episode
succeeded.

    MUJOCO_GL=egl python benchmarks/policy_videos.py
"""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")

from pathlib import Path

from connector_envs.benchmark import FIRST_LEADERBOARD_SEED
from connector_envs.protocol import PAPER
from connector_envs.registry import ENV_IDS
from connector_envs.render import record_episode
from connector_envs.strategies.shipped import policy_card, shipped_policies

ROOT = Path(__file__).resolve().parent.parent


def main() -> None:
    for name in shipped_policies():
        card = policy_card(name)
        path, success = record_episode(
            ENV_IDS[card["env"]],
            card["operation"],
            f"policy:{name}",
            FIRST_LEADERBOARD_SEED,
            ROOT / "docs" / "rl_videos" / f"{name}.gif",
            every=2,
            width=320,
            height=240,
            protocol=PAPER.with_settings(perturbation=card["perturbation"]),
        )
        print(
            f"wrote {path.relative_to(ROOT)} ({path.stat().st_size // 1024} KiB): {'success' if success else 'failure'}"
        )


if __name__ == "__main__":
    main()
