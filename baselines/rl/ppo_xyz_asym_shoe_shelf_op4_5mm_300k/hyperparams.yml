# the settings of this run; reproduce it with `connector-envs train --hyperparams` this file
ppo:
  Connector/ShoeShelf-v0:
    batch_size: 256
    clip_range: 0.2
    controlled_axes:
    - 0
    - 1
    - 2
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
    privileged_critic: true
    residual_scale: 0.5
    residual_until_inserted: false
    search_box: 1.5
    time_feature: true
    turn_engaged_screw: true
