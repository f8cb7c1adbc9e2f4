"""Make the shipped policies (``policies/NAME/``, reachable as ``policy:NAME`` from an installed package)
from the training runs under ``baselines/rl``: rerun after a pick changes.

    python benchmarks/ship_policies.py
"""

from __future__ import annotations

import shutil
from pathlib import Path

from connector_envs.strategies.shipped import package_policy

ROOT = Path(__file__).resolve().parent.parent
RUNS = ROOT / "baselines" / "rl"
#: name -> (the picked model of a run, what it is)
SHIPPED = {
    "plane-op9": (
        "residual_grid_plane_op9_500k/checkpoints/model_300000_steps.zip",
        "mortise-tenon: residual PPO on the Grid Search, trained on the simulation before its validity "
        "fixes; on the fixed simulation no better than the Grid (docs/rl.md)",
    ),
    "plane-op1": (
        "residual_grid_plane_op1_500k/checkpoints/model_400000_steps.zip",
        "dowel: residual PPO on the Grid Search, trained on the simulation before its validity fixes; on "
        "the fixed simulation worse than the Grid (docs/rl.md)",
    ),
    "shoe-shelf-op1": (
        "timereward_grid_shoe_shelf_op1_500k/best_model.zip",
        "screw: residual PPO on the Grid Search (steps-until-success reward), trained on the simulation "
        "before its validity fixes; on the fixed simulation no better than the Grid (docs/rl.md)",
    ),
    "lego-op7": (
        "residual_hybrid_lego_op7_300k/checkpoints/model_100000_steps.zip",
        "mortise-tenon (LEGO head onto the neck stud): residual PPO on the Force-Position Hybrid, trained on "
        "the fixed simulation; beats the Hybrid on the protocol's trials, below the Spiral (docs/rl.md)",
    ),
    "lego-op7-ppo": (
        "ppo_xyz_asym_lego_op7_600k/checkpoints/model_450000_steps.zip",
        "mortise-tenon (LEGO head onto the neck stud): PPO alone (no scripted base; asymmetric critic in "
        "training), trained on the fixed simulation; 0.98 on the protocol's trials against the Hybrid's 0.76 "
        "(docs/rl.md)",
    ),
    "chair-op5-ppo": (
        "ppo_xyz_asym_chair_op5_200k/checkpoints/model_100000_steps.zip",
        "dowel (chair operation 5): PPO alone, translation only (asymmetric critic in training), trained on "
        "the fixed simulation; 500 of 500 trials on the leaderboard's seeds against the Hybrid's 488 "
        "(docs/rl.md)",
    ),
    "shoe-shelf-op4-ppo-5mm": (
        "ppo_xyz_asym_shoe_shelf_op4_5mm_500k/checkpoints/model_400032_steps.zip",
        "screw (shoe shelf operation 4) at the 5 mm variant's bound: PPO alone, translation only, the "
        "scripted turn once the screw engages (asymmetric critic in training); 0.98 of 100 trials at 5 mm "
        "against the Hybrid's 0.65 and the Spiral's 0.84 (docs/rl.md)",
    ),
}


def main() -> None:
    root = ROOT / "policies"
    for name, (model, description) in SHIPPED.items():
        if not (RUNS / model).is_file():  # checkpoints are not committed unless picked: keep the package
            print(f"kept {root / name}: its source {RUNS / model} is not in this checkout")
            continue
        shutil.rmtree(root / name, ignore_errors=True)
        out = package_policy(RUNS / model, name, root, description)
        # the card names the source inside the repository, wherever the checkout lies
        card = out.parent / "card.yml"
        card.write_text(card.read_text().replace(str(ROOT) + "/", ""))
        print(f"wrote {out.parent} ({sum(f.stat().st_size for f in out.parent.iterdir()) // 1024} KiB)")


if __name__ == "__main__":
    main()
