# @package _global_
# Paper Fig. 6 (tanks on land): policy improvement, feeding and temperature strategy.
#   aquajax-train +experiment=paper_fig6_tank [mdp=...]
defaults:
  - override /system: tank
experiment: paper_fig6_tank
train:
  episodes: 30000
  seeds: 10
hydra:
  run:                     # one directory per invocation; results/<experiment>/<mdp>/latest points at the newest
    dir: results/${experiment}/${mdp_name}/${now:%Y-%m-%d_%H-%M-%S}
