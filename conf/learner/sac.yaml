# SAC from rejax (the [deeprl] extra), trained by aquajax/experiment/deeprun.py with a continuous feeding level (and tank
# temperature); judged by its squashed Gaussian's mean. agent.* and train.* but train.seeds, train.disturbance
# and train.disturbance_seed are the tabular trainer's, not read here.
name: sac
actions: continuous        # continuous or continuous_bounds (see conf/learner/ppo.yaml; rejax's SAC also takes the grid)
observe: []                # added to [w / w_top, t / horizon, w_ref / w_top]: water, error (see conf/learner/ppo.yaml)
learning_rate_decay: none # none: learner.rejax.learning_rate throughout (linear: PPO only)
chunks: 10                 # training chunks: progress and a checkpoint after each
cages: 1024                # train.disturbance=true: disturbed cages each seed draws; every episode starts on one at random
rejax:                     # rejax's SAC keywords; rejax's defaults for those left out
  total_timesteps: 500000  # env steps per seed
  num_envs: 256            # envs stepped per update: 10 seeds at 64 ran 4.9e3 env steps/s on 2 cores
  buffer_size: 131072
  fill_buffer: 2048
  batch_size: 256
  num_epochs: 1            # gradient steps per iteration (num_envs env steps)
  learning_rate: 0.0003
  gamma: 0.99
  target_update_freq: 1
  polyak: 0.99
  target_entropy_ratio: 0.98
  normalize_rewards: true
  agent_kwargs:
    hidden_layer_sizes: [64, 64]
    activation: swish
