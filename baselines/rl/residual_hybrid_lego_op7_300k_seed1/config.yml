algo: ppo
env: Connector/LegoFigure-v0
hyperparams:
  batch_size: 256
  clip_range: 0.2
  curriculum: null
  ent_coef: 0.0
  gae_lambda: 0.95
  gamma: 0.99
  learning_rate: 0.0003
  n_envs: 2
  n_epochs: 10
  n_steps: 512
  normalize: true
  policy: MlpPolicy
  policy_kwargs:
    log_std_init: -1.6
    net_arch:
    - 256
    - 256
inputs:
  controlled_axes:
  - 0
  - 1
  - 2
  privileged_critic: false
  residual: hybrid
  residual_scale: 0.5
  residual_until_inserted: true
  time_feature: true
operation: 7
seed: 1
steps: 300000
