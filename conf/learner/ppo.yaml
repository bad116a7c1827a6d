# PPO from rejax (the [deeprl] extra: pip install -e '.[deeprl]'), trained by aquajax/experiment/deeprun.py: every
# seed in one jitted vmap, in chunks; judged by its deterministic policy (the Gaussian's mean, or the most
# probable grid action) with the metrics and baselines of a table. agent.* and train.* but train.seeds,
# train.disturbance and train.disturbance_seed are the tabular trainer's, not read here.
name: ppo
actions: continuous        # continuous: a feeding level (and tank temperature), acted in [-1, 1] and mapped onto the grid's bounds; continuous_bounds: acted in the bounds' own units; grid: the table's actions
observe: [error]           # added to [w / w_top, t / horizon, w_ref / w_top]: water (the day's T, DO, UIA as the model weighs them), error ((w - w_ref) / w_ref; without it some seeds starve in the [-1, 1] box: docs/baselines.md)
learning_rate_decay: linear # linear: learner.rejax.learning_rate falls linearly to 0 over the run's gradient steps (cages 1.59 +- 0.36 % against 1.97 +- 0.40 % with none); none: constant
chunks: 10                 # training chunks: progress and a checkpoint after each
cages: 1024                # train.disturbance=true: disturbed cages each seed draws; every episode starts on one at random
rejax:                     # rejax's PPO keywords; rejax's defaults for those left out
  total_timesteps: 1000000 # env steps per seed
  num_envs: 64
  num_steps: 64
  num_minibatches: 16
  num_epochs: 8
  learning_rate: 0.0003
  gamma: 0.99              # 1 (the tables' tracking discount) failed in a first try
  gae_lambda: 0.95
  clip_eps: 0.2
  ent_coef: 0.01
  vf_coef: 0.5
  normalize_rewards: true  # per-step rewards span about -2.4e3 to -0.01
  agent_kwargs:
    hidden_layer_sizes: [64, 64]
    activation: swish
