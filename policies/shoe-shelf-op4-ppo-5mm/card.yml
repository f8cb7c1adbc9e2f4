description: 'screw (shoe shelf operation 4) at the 5 mm variant''s bound: PPO alone,
  translation only, the scripted turn once the screw engages (asymmetric critic in
  training); 0.98 of 100 trials at 5 mm against the Hybrid''s 0.65 and the Spiral''s
  0.84 (docs/rl.md)'
source: baselines/rl/ppo_xyz_asym_shoe_shelf_op4_5mm_500k/checkpoints/model_400032_steps.zip
source_sha256: e3a5843b46b8268658f290e35c8ba23d496fbac87040ad00a5d17866a916109f
