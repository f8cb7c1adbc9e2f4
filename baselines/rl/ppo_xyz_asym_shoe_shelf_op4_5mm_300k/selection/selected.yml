selected: baselines/rl/ppo_xyz_asym_shoe_shelf_op4_5mm_300k/model.zip
rows:
- steps: 150000
  final: false
  model: baselines/rl/ppo_xyz_asym_shoe_shelf_op4_5mm_300k/checkpoints/model_150000_steps.zip
  success: 0.7333333333333333
  median_steps: 308.0
- steps: 175000
  final: false
  model: baselines/rl/ppo_xyz_asym_shoe_shelf_op4_5mm_300k/checkpoints/model_175000_steps.zip
  success: 0.7933333333333333
  median_steps: 306
- steps: 200000
  final: false
  model: baselines/rl/ppo_xyz_asym_shoe_shelf_op4_5mm_300k/checkpoints/model_200000_steps.zip
  success: 0.8533333333333334
  median_steps: 311.5
- steps: 225000
  final: false
  model: baselines/rl/ppo_xyz_asym_shoe_shelf_op4_5mm_300k/checkpoints/model_225000_steps.zip
  success: 0.8266666666666667
  median_steps: 311.5
- steps: 250000
  final: false
  model: baselines/rl/ppo_xyz_asym_shoe_shelf_op4_5mm_300k/checkpoints/model_250000_steps.zip
  success: 0.9
  median_steps: 312
- steps: 275000
  final: false
  model: baselines/rl/ppo_xyz_asym_shoe_shelf_op4_5mm_300k/checkpoints/model_275000_steps.zip
  success: 0.9466666666666667
  median_steps: 319.0
- steps: 300000
  final: false
  model: baselines/rl/ppo_xyz_asym_shoe_shelf_op4_5mm_300k/checkpoints/model_300000_steps.zip
  success: 0.9333333333333333
  median_steps: 323.0
- steps: 300000
  final: true
  model: baselines/rl/ppo_xyz_asym_shoe_shelf_op4_5mm_300k/model.zip
  success: 0.96
  median_steps: 317.0
baseline:
  name: hybrid
  success: 0.6733333333333333
  median_steps: 435
seeds:
- 9000
- 9149
from_step: 150000
perturbation: 0.005
