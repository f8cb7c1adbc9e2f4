description: 'dowel (chair operation 5): PPO alone, translation only (asymmetric critic
  in training), trained on the fixed simulation; 500 of 500 trials on the leaderboard''s
  seeds against the Hybrid''s 488 (docs/rl.md)'
source: baselines/rl/ppo_xyz_asym_chair_op5_200k/checkpoints/model_100000_steps.zip
source_sha256: 1736b462f053f0fe821765a2865f62610e685a2207da7e7197c65aed580e3f93
