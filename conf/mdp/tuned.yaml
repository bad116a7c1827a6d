# @package _global_
# The default learner: the tracking preset (error after the step, lambda 0.1, gamma 1, no
# early stop) with settings tuned against the baselines (docs/baselines.md, "The default
# learner"): a weight grid that covers the whole reference (to 450 g; the reference ends at
# 433 g), per system a finer feeding grid and a shorter exploration schedule
# (system.tuned.*), and Watkins's Q(lambda) with lambda 0.8 as the learner (10 seeds: cages
# 3.42 % against Q-learning's 4.17 %, Fig. 6 tanks 3.02 % against 8.82 %); `learner=q_learning`
# on the command line still picks the paper's. The paper presets (tracking, literal,
# authors_code) are unchanged, Q-learning included.
defaults:
  - tracking
  - override /learner: q_lambda
discretise:
  w_max: 450.0
agent:
  t_eps: ${system.tuned.t_eps}
system:
  n_feed: ${system.tuned.n_feed}
mdp_name: tuned
