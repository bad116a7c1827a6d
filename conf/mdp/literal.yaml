# @package _global_
# The paper's text read literally (sections 3-5, Tables 1-3, Algorithm 1): daily Euler
# step, tracking error at the state's weight (eq. 8), lambda 0.5, gamma 0.8, Q = 0,
# the culture period as episode, stop after one episode with an unchanged greedy policy.
reward:
  timing: current
  lam: 0.5
agent:
  alpha: 0.1
  gamma: 0.8
  q_init: 0.0
  q_init_max_feed: 0.0
train:
  episode_end: fixed
  max_steps: null
  stop_patience: 1
  stop_patience_per_state: null
  stop_on: table
system:
  step_days: 1.0
mdp_name: literal
