description: 'dowel: residual PPO on the Grid Search, trained on the simulation before
  its validity fixes; on the fixed simulation worse than the Grid (docs/rl.md)'
source: baselines/rl/residual_grid_plane_op1_500k/checkpoints/model_400000_steps.zip
source_sha256: 796aa4a9ce0fca5e7cd3d7404859deeda9e8a61c8308332676c7672a82fb5732
