# @package _global_
# The default learner: the tracking preset (error after the step, lambda 0.1, gamma 1, no
# early stop) with settings tuned against the baselines (docs/baselines.md, "The default
# learner"): a weight grid that covers the whole reference (to 450 g; the reference ends at
# 433 g), and per system a finer feeding grid and a shorter exploration schedule
# (system.tuned.*). The paper presets (tracking, literal, authors_code) are unchanged.
defaults:
  - tracking
discretise:
  w_max: 450.0
agent:
  t_eps: ${system.tuned.t_eps}
system:
  n_feed: ${system.tuned.n_feed}
mdp_name: tuned
