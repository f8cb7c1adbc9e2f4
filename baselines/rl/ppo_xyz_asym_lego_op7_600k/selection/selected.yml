selected: baselines/rl/ppo_xyz_asym_lego_op7_600k/checkpoints/model_450000_steps.zip
rows:
- steps: 300000
  final: false
  model: baselines/rl/ppo_xyz_asym_lego_op7_600k/checkpoints/model_300000_steps.zip
  success: 0.96
  median_steps: 19.0
- steps: 350000
  final: false
  model: baselines/rl/ppo_xyz_asym_lego_op7_600k/checkpoints/model_350000_steps.zip
  success: 0.9466666666666667
  median_steps: 19.0
- steps: 400000
  final: false
  model: baselines/rl/ppo_xyz_asym_lego_op7_600k/checkpoints/model_400000_steps.zip
  success: 0.9533333333333334
  median_steps: 19
- steps: 450000
  final: false
  model: baselines/rl/ppo_xyz_asym_lego_op7_600k/checkpoints/model_450000_steps.zip
  success: 0.9933333333333333
  median_steps: 19
- steps: 500000
  final: false
  model: baselines/rl/ppo_xyz_asym_lego_op7_600k/checkpoints/model_500000_steps.zip
  success: 0.9866666666666667
  median_steps: 19.0
- steps: 550000
  final: false
  model: baselines/rl/ppo_xyz_asym_lego_op7_600k/checkpoints/model_550000_steps.zip
  success: 0.9666666666666667
  median_steps: 19
- steps: 600000
  final: false
  model: baselines/rl/ppo_xyz_asym_lego_op7_600k/checkpoints/model_600000_steps.zip
  success: 0.98
  median_steps: 19
- steps: 600000
  final: true
  model: baselines/rl/ppo_xyz_asym_lego_op7_600k/model.zip
  success: 0.9533333333333334
  median_steps: 19
baseline:
  name: hybrid
  success: 0.7733333333333333
  median_steps: 102.0
seeds:
- 9000
- 9149
from_step: 300000
