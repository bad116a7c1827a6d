# @package _global_
# Paper Table 6 (tanks on land): exploration duration t_eps.
#   aquajax-train +experiment=paper_table6 [mdp=...]
defaults:
  - override /system: tank
experiment: paper_table6
train:
  episodes: 30000
  seeds: 10
grid:
  agent.t_eps: [3000, 6000, 9000]
hydra:
  run:                     # one directory per invocation; results/<experiment>/<mdp>/latest points at the newest
    dir: results/${experiment}/${mdp_name}/${now:%Y-%m-%d_%H-%M-%S}
