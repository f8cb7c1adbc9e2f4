selected: baselines/rl/ppo_xyz_asym_chair_op5_200k/checkpoints/model_100000_steps.zip
rows:
- steps: 100000
  final: false
  model: baselines/rl/ppo_xyz_asym_chair_op5_200k/checkpoints/model_100000_steps.zip
  success: 1.0
  median_steps: 21.0
- steps: 125000
  final: false
  model: baselines/rl/ppo_xyz_asym_chair_op5_200k/checkpoints/model_125000_steps.zip
  success: 1.0
  median_steps: 20.0
- steps: 150000
  final: false
  model: baselines/rl/ppo_xyz_asym_chair_op5_200k/checkpoints/model_150000_steps.zip
  success: 1.0
  median_steps: 19.0
baseline:
  name: hybrid
  success: 0.9533333333333334
  median_steps: 57
seeds:
- 9000
- 9149
from_step: 100000
