# @package _global_
# Paper Table 5 (tanks on land): learning rate alpha x discount factor gamma.
#   aquajax-train +experiment=paper_table5 [mdp=...]
# All 8 points x seeds train in one compiled call.
defaults:
  - override /system: tank
experiment: paper_table5
train:
  episodes: 30000
  seeds: 10
grid:
  agent.alpha: [0.1, 0.5]
  agent.gamma: [0.1, 0.5, 0.7, 1.0]
hydra:
  run:                     # one directory per invocation; results/<experiment>/<mdp>/latest points at the newest
    dir: results/${experiment}/${mdp_name}/${now:%Y-%m-%d_%H-%M-%S}
