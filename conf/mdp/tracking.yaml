# @package _global_
# MDP choices under which the paper's method reaches its tracking quality (docs/reproduction.md): the tracking error after the step enters the reward (so an
# action is judged by its consequence), a small feed penalty (lambda 0.1), and an
# undiscounted return over the finite culture period (gamma 1). The table starts at 0 as in
# Algorithm 1. The exact-equality stopping rule never holds for long under exploration
# (docs/reproduction.md), so runs train their whole episode budget.
reward:
  timing: next
  lam: 0.1
agent:
  alpha: 0.1
  gamma: 1.0
  q_init: 0.0
  q_init_max_feed: 0.0
train:
  episode_end: fixed
  max_steps: null
  stop_patience: 0
  stop_patience_per_state: null
  stop_on: table
system:
  step_days: 1.0
mdp_name: tracking
