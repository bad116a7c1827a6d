# @package _global_
# Behaves like the authors' public code (docs/reproduction.md, "Why the authors' code did not underfeed"): 7 days of growth per daily
# decision (and 7 days of feed), its growth formula, lambda 0.1, alpha 0.5, gamma 0.5,
# 10-day time bins, Q = 0 with the largest-feeding column at 1, the error of the weight
# before the step against the previous day's reference, episodes that end in the last time
# and weight bin (capped here at 400 days; the culture period is 335), and the stopping rule
# "greedy policy unchanged for 0.7 x states episodes" (1.2 x for tanks).
defaults:
  - override /growth: authors_code
reward:
  timing: previous
  lam: 0.1
agent:
  alpha: 0.5
  gamma: 0.5
  t_eps: ${system.authors_code.t_eps}
  q_init: 0.0
  q_init_max_feed: 1.0
discretise:
  dt: 10
train:
  episode_end: last_bins
  max_steps: 400
  stop_patience_per_state: ${system.authors_code.stop_patience_per_state}
  stop_on: table
system:
  step_days: 7.0
  temp_min: ${system.authors_code.temp_min}
  temp_max: ${system.authors_code.temp_max}
mdp_name: authors_code
