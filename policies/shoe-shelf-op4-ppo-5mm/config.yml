algo: ppo
env: Connector/ShoeShelf-v0
hyperparams:
  batch_size: 256
  clip_range: 0.2
  curriculum:
    end: 0.005
    fraction: 0.5
    start: 0.0005
  ent_coef: 0.0
  env_kwargs:
    perturbation: 0.005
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
  search_box: 1.5
  time_feature: true
  turn_engaged_screw: true
operation: 4
resumed_from:
  model: baselines/rl/ppo_xyz_asym_shoe_shelf_op4_5mm_300k/model.zip
  steps: 300032
seed: 0
steps: 500000
