# Ray Tune search spaces for `python train.py sweep`, per env id and algorithm.
# A key is `seed` (the run's base seed) or any key of ppo.yml / sac.yml, whose value it
# overrides in that trial. A value is a sampler or a constant:
#   {grid: [a, b, ...]}      every value, each run --num-samples times
#   {choice: [a, b, ...]}    one value drawn per sample
#   {uniform: [lo, hi]}, {loguniform: [lo, hi]}, {randint: [lo, hi]}
hexapod_env/ElSpiderGait-v0: &gait
  ppo:
    seed: {grid: [0, 1, 2]}
    learning_rate: {loguniform: [1.0e-4, 1.0e-3]}
    gamma: {choice: [0.9, 0.95, 0.99]}
  sac:
    seed: {grid: [0, 1, 2]}
    learning_rate: {loguniform: [1.0e-4, 1.0e-3]}
hexapod_env/ElSpiderGait-v1: *gait
hexapod_env/ElSpiderBody-v0:
  ppo:
    seed: {grid: [0, 1, 2]}
    learning_rate: {loguniform: [1.0e-4, 1.0e-3]}
    gamma: {choice: [0.95, 0.98, 0.99]}
  sac:
    seed: {grid: [0, 1, 2]}
    learning_rate: {loguniform: [1.0e-4, 1.0e-3]}
