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
  run:
    dir: results/${experiment}/${mdp_name}
