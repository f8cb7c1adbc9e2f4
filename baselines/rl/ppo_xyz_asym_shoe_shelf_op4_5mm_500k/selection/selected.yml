selected: baselines/rl/ppo_xyz_asym_shoe_shelf_op4_5mm_500k/checkpoints/model_400032_steps.zip
rows:
- steps: 400032
  final: false
  model: baselines/rl/ppo_xyz_asym_shoe_shelf_op4_5mm_500k/checkpoints/model_400032_steps.zip
  success: 0.98
  median_steps: 317
- steps: 425032
  final: false
  model: baselines/rl/ppo_xyz_asym_shoe_shelf_op4_5mm_500k/checkpoints/model_425032_steps.zip
  success: 0.9733333333333334
  median_steps: 311.0
- steps: 450032
  final: false
  model: baselines/rl/ppo_xyz_asym_shoe_shelf_op4_5mm_500k/checkpoints/model_450032_steps.zip
  success: 0.9533333333333334
  median_steps: 318
- steps: 475032
  final: false
  model: baselines/rl/ppo_xyz_asym_shoe_shelf_op4_5mm_500k/checkpoints/model_475032_steps.zip
  success: 0.9666666666666667
  median_steps: 327
- steps: 500032
  final: false
  model: baselines/rl/ppo_xyz_asym_shoe_shelf_op4_5mm_500k/checkpoints/model_500032_steps.zip
  success: 0.9733333333333334
  median_steps: 332.5
- steps: 500000
  final: true
  model: baselines/rl/ppo_xyz_asym_shoe_shelf_op4_5mm_500k/model.zip
  success: 0.94
  median_steps: 318
baseline:
  name: hybrid
  success: 0.6733333333333333
  median_steps: 435
seeds:
- 9000
- 9149
from_step: 400000
perturbation: 0.005
