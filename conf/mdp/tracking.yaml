# @package _global_
# MDP choices under which the paper's method reaches its tracking quality (README,
# "Reproducing the paper"): the error after the step enters the reward, a small feed
# penalty, an undiscounted finite-horizon return, an initial table that prefers the
# largest feeding level where nothing was learnt, and a patient stopping rule.
reward:
  timing: next
  lam: 0.1
agent:
  alpha: 0.1
  gamma: 1.0
  q_init: 0.0
  q_init_max_feed: 1.0
train:
  episode_end: fixed
  max_steps: null
  stop_patience: 0
  stop_patience_per_state: null
system:
  step_days: 1.0
mdp_name: tracking
