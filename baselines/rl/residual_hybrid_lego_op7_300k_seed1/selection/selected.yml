selected: baselines/rl/residual_hybrid_lego_op7_300k_seed1/checkpoints/model_75000_steps.zip
rows:
- steps: 25000
  final: false
  model: baselines/rl/residual_hybrid_lego_op7_300k_seed1/checkpoints/model_25000_steps.zip
  success: 0.8066666666666666
  median_steps: 110
- steps: 50000
  final: false
  model: baselines/rl/residual_hybrid_lego_op7_300k_seed1/checkpoints/model_50000_steps.zip
  success: 0.8
  median_steps: 116.5
- steps: 75000
  final: false
  model: baselines/rl/residual_hybrid_lego_op7_300k_seed1/checkpoints/model_75000_steps.zip
  success: 0.8333333333333334
  median_steps: 118
- steps: 100000
  final: false
  model: baselines/rl/residual_hybrid_lego_op7_300k_seed1/checkpoints/model_100000_steps.zip
  success: 0.7466666666666667
  median_steps: 121.5
- steps: 125000
  final: false
  model: baselines/rl/residual_hybrid_lego_op7_300k_seed1/checkpoints/model_125000_steps.zip
  success: 0.78
  median_steps: 125
- steps: 150000
  final: false
  model: baselines/rl/residual_hybrid_lego_op7_300k_seed1/checkpoints/model_150000_steps.zip
  success: 0.7733333333333333
  median_steps: 102.5
- steps: 175000
  final: false
  model: baselines/rl/residual_hybrid_lego_op7_300k_seed1/checkpoints/model_175000_steps.zip
  success: 0.8266666666666667
  median_steps: 135.5
- steps: 200000
  final: false
  model: baselines/rl/residual_hybrid_lego_op7_300k_seed1/checkpoints/model_200000_steps.zip
  success: 0.7733333333333333
  median_steps: 135.0
- steps: 225000
  final: false
  model: baselines/rl/residual_hybrid_lego_op7_300k_seed1/checkpoints/model_225000_steps.zip
  success: 0.7666666666666667
  median_steps: 158
- steps: 250000
  final: false
  model: baselines/rl/residual_hybrid_lego_op7_300k_seed1/checkpoints/model_250000_steps.zip
  success: 0.7866666666666666
  median_steps: 151.0
- steps: 275000
  final: false
  model: baselines/rl/residual_hybrid_lego_op7_300k_seed1/checkpoints/model_275000_steps.zip
  success: 0.8066666666666666
  median_steps: 123
- steps: 300000
  final: false
  model: baselines/rl/residual_hybrid_lego_op7_300k_seed1/checkpoints/model_300000_steps.zip
  success: 0.7266666666666667
  median_steps: 149
- steps: 300000
  final: true
  model: baselines/rl/residual_hybrid_lego_op7_300k_seed1/model.zip
  success: 0.7933333333333333
  median_steps: 141
baseline:
  name: hybrid
  success: 0.7733333333333333
  median_steps: 102.0
seeds:
- 9000
- 9149
