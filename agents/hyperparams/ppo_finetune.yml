# PPO hyperparameters for fine-tuning a policy cloned from tuned constants (train.py
# --init-from <run>/cloned/model.zip --hyperparams agents/hyperparams/ppo_finetune.yml).
# The network is ppo.yml's, so the clone's weights fit. The default learning rate, 10 epochs
# and clip 0.2 moved the clone of ElSpiderCourse-v0 by an approximate KL of 0.05-0.1 per
# update and its training reward fell from 24.9 to about 20 in the first updates
# (runs/course-v0-ppo-0): here each update moves it less, on twice the rollout.
hexapod_env/ElSpiderCourse-v0:
  n_envs: 2
  normalize: true
  policy: MlpPolicy
  n_steps: 512            # per env; one env step = one gait phase
  batch_size: 128
  n_epochs: 5
  gamma: 0.95
  gae_lambda: 0.95
  learning_rate: 3.0e-5
  clip_range: 0.1
  ent_coef: 0.0
  policy_kwargs: {net_arch: [64, 64], log_std_init: -1.0}
hexapod_env/ElSpiderBody-v1:  # the same gentle steps for the cloned Body-v1 policy (ppo.yml's network)
  n_envs: 2
  normalize: true
  policy: MlpPolicy
  n_steps: 1024           # per env; one env step = 0.1 s
  batch_size: 256
  n_epochs: 5
  gamma: 0.98
  gae_lambda: 0.95
  learning_rate: 3.0e-5
  clip_range: 0.1
  ent_coef: 0.0
  policy_kwargs: {net_arch: [64, 64], log_std_init: -1.0}
