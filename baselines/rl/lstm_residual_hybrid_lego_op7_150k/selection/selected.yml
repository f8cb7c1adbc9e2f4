selected: baselines/rl/lstm_residual_hybrid_lego_op7_150k/checkpoints/model_100000_steps.zip
rows:
- steps: 25000
  final: false
  model: baselines/rl/lstm_residual_hybrid_lego_op7_150k/checkpoints/model_25000_steps.zip
  success: 0.7933333333333333
  median_steps: 105
- steps: 50000
  final: false
  model: baselines/rl/lstm_residual_hybrid_lego_op7_150k/checkpoints/model_50000_steps.zip
  success: 0.7466666666666667
  median_steps: 115.5
- steps: 75000
  final: false
  model: baselines/rl/lstm_residual_hybrid_lego_op7_150k/checkpoints/model_75000_steps.zip
  success: 0.8133333333333334
  median_steps: 113.5
- steps: 100000
  final: false
  model: baselines/rl/lstm_residual_hybrid_lego_op7_150k/checkpoints/model_100000_steps.zip
  success: 0.84
  median_steps: 119.0
- steps: 125000
  final: false
  model: baselines/rl/lstm_residual_hybrid_lego_op7_150k/checkpoints/model_125000_steps.zip
  success: 0.7933333333333333
  median_steps: 128
- steps: 150000
  final: false
  model: baselines/rl/lstm_residual_hybrid_lego_op7_150k/checkpoints/model_150000_steps.zip
  success: 0.8266666666666667
  median_steps: 126.0
- steps: 150000
  final: true
  model: baselines/rl/lstm_residual_hybrid_lego_op7_150k/model.zip
  success: 0.8333333333333334
  median_steps: 127
baseline:
  name: hybrid
  success: 0.7733333333333333
  median_steps: 102.0
seeds:
- 9000
- 9149
