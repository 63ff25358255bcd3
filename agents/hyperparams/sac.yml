# SAC hyperparameters per environment id. Every key is required.
hexapod_env/ElSpiderGait-v0: &gait
  n_envs: 2
  normalize: true
  policy: MlpPolicy
  learning_rate: 3.0e-4
  buffer_size: 100000
  batch_size: 128
  learning_starts: 200
  gamma: 0.95
  tau: 0.02
  train_freq: 1
  gradient_steps: 1
  policy_kwargs: {net_arch: [64, 64]}
hexapod_env/ElSpiderGait-v1: *gait  # same observation and reward; only the action box differs
hexapod_env/ElSpiderCourse-v0: *gait  # Gait-v1 over courses, schedules and randomised robots
hexapod_env/ElSpiderBody-v0: &body
  n_envs: 2
  normalize: true
  policy: MlpPolicy
  learning_rate: 3.0e-4
  buffer_size: 200000
  batch_size: 256
  learning_starts: 1000
  gamma: 0.98
  tau: 0.02
  train_freq: 1
  gradient_steps: 1
  policy_kwargs: {net_arch: [64, 64]}
hexapod_env/ElSpiderBody-v1: *body  # same observation and reward; v1 adds the steps' plan to the action
