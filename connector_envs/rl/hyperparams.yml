# Hyperparameters per algorithm and env id (rl-zoo style). "default" applies to every env id, an env id's
# own entry overrides it. Keys other than the algorithm's constructor arguments:
#   n_envs: parallel envs; normalize: VecNormalize observations and rewards;
#   curriculum: hidden perturbation (m) grown from start to end over the first `fraction` of training;
#   time_feature: append the fraction of the step budget used to the observation;
#   residual_scale: with --residual STRATEGY, the env action is clip(base + residual_scale * policy);
#   controlled_axes: the action components the policy sets (0-2 x, y, z; 3-4 roll, pitch; 5 yaw);
#   residual_until_inserted: the correction stops once the base strategy has the part going in;
#   turn_engaged_screw: once the held screw engages, the scripted turn drives it home (in training, one
#     decision whose reward is the turn's, discounted);
#   search_box: k > 0 keeps the believed lateral position within k x the perturbation bound of the target;
#   env_kwargs: AssemblyEnv arguments for the training envs (the evaluation callback's too; the leaderboard
#     protocol always evaluates in the default env), e.g. the reward's distance_weight and time_penalty.
#   learning_rate: a number, or {start: a, end: b} for a linear schedule over the training.
#   privileged_critic (ppo, MlpPolicy): the critic also sees the hidden offset and the true errors during
#     training (asymmetric actor-critic, connector_envs/rl/privileged.py); only the actor is evaluated.
# The "residual" entry applies on top of the others when a residual policy is trained.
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
    time_feature: true
    policy_kwargs: {net_arch: [256, 256]}
  residual:
    # the base strategy already searches the full 3 mm: no curriculum; the policy corrects the translation
    # only, with small initial exploration noise so that the first rollouts succeed about as often as the
    # base strategy (std 0.2 * scale 0.5 = 0.1 action = 0.2 mm per step); once the base has the part going
    # in, it seats it unchanged (residual_until_inserted). Reward: the env's dense default; the
    # steps-until-success reward (env_kwargs: {distance_weight: 0.0, time_penalty: 0.02}, gamma: 0.995)
    # did worse on a dowel (docs/rl.md)
    curriculum: null
    residual_scale: 0.5
    controlled_axes: [0, 1, 2]
    residual_until_inserted: true
    policy_kwargs: {net_arch: [256, 256], log_std_init: -1.6}
recurrent_ppo:
  # sb3-contrib's RecurrentPPO: an LSTM between the features and the MLP heads gives the policy a memory of
  # where it has already searched (beside the time feature, which says only how long). Its update steps
  # through every rollout step by step (the sequences hold episode starts), ~1 s per minibatch here: one
  # minibatch per epoch (batch_size = n_steps * n_envs) and 4 epochs keep it near PPO's wall time
  default:
    n_envs: 2
    policy: MlpLstmPolicy
    n_steps: 512
    batch_size: 1024
    n_epochs: 4
    learning_rate: 3.0e-4
    gamma: 0.99
    gae_lambda: 0.95
    ent_coef: 0.0
    clip_range: 0.2
    normalize: true
    curriculum: {start: 0.0005, end: 0.003, fraction: 0.5}
    time_feature: true
    policy_kwargs: {net_arch: [128, 128], lstm_hidden_size: 128}
  residual:
    curriculum: null
    residual_scale: 0.5
    controlled_axes: [0, 1, 2]
    residual_until_inserted: true
    policy_kwargs: {net_arch: [128, 128], lstm_hidden_size: 128, log_std_init: -1.6}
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
    time_feature: true
  residual:
    curriculum: null
    residual_scale: 0.5
    controlled_axes: [0, 1, 2]
    residual_until_inserted: true
