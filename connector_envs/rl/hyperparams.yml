# Hyperparameters per algorithm and env id (rl-zoo style). "default" applies to every env id, an env id's
# own entry overrides it. Keys other than the algorithm's constructor arguments:
#   n_envs: parallel envs; normalize: VecNormalize observations and rewards;
#   curriculum: hidden perturbation (m) grown from start to end over the first `fraction` of training.
ppo:
  default:
    n_envs: 2
    policy: MlpPolicy
    n_steps: 512
    batch_size: 256
    n_epochs: 10
    learning_rate: 3.0e-4
    gamma: 0.99
    gae_lambda: 0.95
    ent_coef: 0.0
    clip_range: 0.2
    normalize: true
    curriculum: {start: 0.0005, end: 0.003, fraction: 0.5}
    policy_kwargs: {net_arch: [256, 256]}
sac:
  default:
    n_envs: 2
    policy: MlpPolicy
    learning_rate: 3.0e-4
    buffer_size: 300000
    batch_size: 256
    learning_starts: 2000
    gamma: 0.99
    tau: 0.005
    train_freq: 1
    gradient_steps: 1
    normalize: true
    curriculum: {start: 0.0005, end: 0.003, fraction: 0.5}
    policy_kwargs: {net_arch: [256, 256]}
