description: 'mortise-tenon (LEGO head onto the neck stud): residual PPO on the Force-Position
  Hybrid, trained on the fixed simulation; beats the Hybrid on the protocol''s trials,
  below the Spiral (docs/rl.md)'
source: baselines/rl/residual_hybrid_lego_op7_300k/checkpoints/model_100000_steps.zip
source_sha256: 6345540e4c13a62a054c597aec917f9b37846d56e16f60a910639abfe4f4467d
