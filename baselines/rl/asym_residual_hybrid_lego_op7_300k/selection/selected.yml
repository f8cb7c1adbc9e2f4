selected: baselines/rl/asym_residual_hybrid_lego_op7_300k/checkpoints/model_100000_steps.zip
rows:
- steps: 25000
  final: false
  model: baselines/rl/asym_residual_hybrid_lego_op7_300k/checkpoints/model_25000_steps.zip
  success: 0.82
  median_steps: 117
- steps: 50000
  final: false
  model: baselines/rl/asym_residual_hybrid_lego_op7_300k/checkpoints/model_50000_steps.zip
  success: 0.8266666666666667
  median_steps: 126.5
- steps: 75000
  final: false
  model: baselines/rl/asym_residual_hybrid_lego_op7_300k/checkpoints/model_75000_steps.zip
  success: 0.8
  median_steps: 122.5
- steps: 100000
  final: false
  model: baselines/rl/asym_residual_hybrid_lego_op7_300k/checkpoints/model_100000_steps.zip
  success: 0.84
  median_steps: 129.5
- steps: 125000
  final: false
  model: baselines/rl/asym_residual_hybrid_lego_op7_300k/checkpoints/model_125000_steps.zip
  success: 0.7933333333333333
  median_steps: 127
- steps: 150000
  final: false
  model: baselines/rl/asym_residual_hybrid_lego_op7_300k/checkpoints/model_150000_steps.zip
  success: 0.8333333333333334
  median_steps: 156
- steps: 175000
  final: false
  model: baselines/rl/asym_residual_hybrid_lego_op7_300k/checkpoints/model_175000_steps.zip
  success: 0.8
  median_steps: 126.5
- steps: 200000
  final: false
  model: baselines/rl/asym_residual_hybrid_lego_op7_300k/checkpoints/model_200000_steps.zip
  success: 0.8066666666666666
  median_steps: 126
- steps: 225000
  final: false
  model: baselines/rl/asym_residual_hybrid_lego_op7_300k/checkpoints/model_225000_steps.zip
  success: 0.82
  median_steps: 131
- steps: 250000
  final: false
  model: baselines/rl/asym_residual_hybrid_lego_op7_300k/checkpoints/model_250000_steps.zip
  success: 0.8333333333333334
  median_steps: 145
- steps: 275000
  final: false
  model: baselines/rl/asym_residual_hybrid_lego_op7_300k/checkpoints/model_275000_steps.zip
  success: 0.82
  median_steps: 166
- steps: 300000
  final: false
  model: baselines/rl/asym_residual_hybrid_lego_op7_300k/checkpoints/model_300000_steps.zip
  success: 0.76
  median_steps: 150.0
- steps: 300000
  final: true
  model: baselines/rl/asym_residual_hybrid_lego_op7_300k/model.zip
  success: 0.7866666666666666
  median_steps: 134.5
baseline:
  name: hybrid
  success: 0.7733333333333333
  median_steps: 102.0
seeds:
- 9000
- 9149
