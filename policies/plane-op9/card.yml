description: 'mortise-tenon: residual PPO on the Grid Search, trained on the simulation
  before its validity fixes; on the fixed simulation no better than the Grid (docs/rl.md)'
source: baselines/rl/residual_grid_plane_op9_500k/checkpoints/model_300000_steps.zip
source_sha256: 0ee53e7add0babde48f9df8ac50872d0c1d96f802d2e8c11204e464c56e78637
