# PPO hyperparameters per environment id (rl-baselines3-zoo style). Every key is required.
hexapod_env/ElSpiderGait-v0: &gait
  n_envs: 2
  normalize: true
  policy: MlpPolicy
  n_steps: 256            # per env; one env step = one gait phase
  batch_size: 64
  n_epochs: 10
  gamma: 0.95
  gae_lambda: 0.95
  learning_rate: 3.0e-4
  clip_range: 0.2
  ent_coef: 0.0
  policy_kwargs: {net_arch: [64, 64], log_std_init: -1.0}
hexapod_env/ElSpiderGait-v1: *gait  # same observation and reward; only the action box differs
hexapod_env/ElSpiderCourse-v0: *gait  # Gait-v1 over courses, schedules and randomised robots
hexapod_env/ElSpiderBody-v0: &body
  n_envs: 2
  normalize: true
  policy: MlpPolicy
  n_steps: 512
  batch_size: 128
  n_epochs: 10
  gamma: 0.98
  gae_lambda: 0.95
  learning_rate: 3.0e-4
  clip_range: 0.2
  ent_coef: 0.0
  policy_kwargs: {net_arch: [64, 64], log_std_init: -1.0}
hexapod_env/ElSpiderBody-v1: *body  # same observation and reward; v1 adds the steps' plan to the action
