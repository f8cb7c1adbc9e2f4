algo: ppo
env: Connector/Chair-v0
hyperparams:
  batch_size: 256
  clip_range: 0.2
  curriculum:
    end: 0.003
    fraction: 0.5
    start: 0.0005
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
    log_std_init: -1.0
    net_arch:
    - 256
    - 256
inputs:
  controlled_axes:
  - 0
  - 1
  - 2
  privileged_critic: true
  residual: null
  residual_scale: 0.5
  residual_until_inserted: false
  time_feature: true
operation: 5
seed: 0
steps: 200000
