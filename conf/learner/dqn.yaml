# DQN (double DQN) from rejax (the [deeprl] extra), trained by aquajax/experiment/deeprun.py on the table's action grid;
# judged by its greedy Q action. rejax fixes its Q network at two hidden layers of 64 (agent_kwargs sets the
# activation only). agent.* and train.* but train.seeds, train.disturbance and train.disturbance_seed are the
# tabular trainer's, not read here.
name: dqn
actions: grid              # DQN needs the action grid
observe: []                # added to [w / w_top, t / horizon, w_ref / w_top]: water, error (see conf/learner/ppo.yaml)
learning_rate_decay: none # none: learner.rejax.learning_rate throughout (linear: PPO only)
chunks: 10                 # training chunks: progress and a checkpoint after each
cages: 1024                # train.disturbance=true: disturbed cages each seed draws; every episode starts on one at random
rejax:                     # rejax's DQN keywords; rejax's defaults for those left out
  total_timesteps: 500000  # env steps per seed
  num_envs: 64             # envs stepped per update: 10 seeds at 32 ran 7.7e3 env steps/s on 2 cores (rejax's 1: slower still)
  buffer_size: 131072
  fill_buffer: 2048
  batch_size: 256
  num_epochs: 1            # gradient steps per iteration (num_envs env steps)
  learning_rate: 0.0003
  gamma: 0.99
  target_update_freq: 1
  polyak: 0.99
  eps_start: 1.0
  eps_end: 0.05
  exploration_fraction: 0.1  # of the whole run's steps
  ddqn: true
  normalize_rewards: true
  agent_kwargs:
    activation: swish
