description: 'mortise-tenon (LEGO head onto the neck stud): PPO alone (no scripted
  base; asymmetric critic in training), trained on the fixed simulation; 0.98 on the
  protocol''s trials against the Hybrid''s 0.76 (docs/rl.md)'
source: baselines/rl/ppo_xyz_asym_lego_op7_600k/checkpoints/model_450000_steps.zip
source_sha256: ce33db14f8f5c54bdac87dab2efc159466385b8e28e2406a820da56097bd17a1
