# PPO hyperparameters for fine-tuning a residual policy (train.py --residual-of FILE
# --hyperparams agents/hyperparams/ppo_residual.yml --init-log-std -2.3). The correction
# starts at zero, at the tuned constants' optimum, where each update's noise only moves it
# away: a small learning rate, a clip of 0.1 and 4,096 steps per update keep its drift
# within ±0.5 % of CoT over 100k steps (runs/body-v1-residual-1); ppo.yml's steps moved it
# by +4 to +12 % (runs/body-v1-residual-0). Neither improved on the constants.
hexapod_env/ElSpiderBody-v1:
  n_envs: 2
  normalize: true
  policy: MlpPolicy
  n_steps: 2048           # per env; one env step = 0.1 s
  batch_size: 512
  n_epochs: 5
  gamma: 0.98
  gae_lambda: 0.95
  learning_rate: 3.0e-5
  clip_range: 0.1
  ent_coef: 0.0
  policy_kwargs: {net_arch: [64, 64], log_std_init: -1.0}
