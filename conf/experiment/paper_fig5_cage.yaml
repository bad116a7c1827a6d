# @package _global_
# Paper Fig. 5 (floating cages at 29.7 C): policy improvement and feeding strategy.
#   aquajax-train +experiment=paper_fig5_cage [mdp=...]
defaults:
  - override /system: cage
experiment: paper_fig5_cage
train:
  episodes: 15000          # Table 3: 15000 episodes for cages
  seeds: 10
hydra:
  run:                     # one directory per invocation; results/<experiment>/<mdp>/latest points at the newest
    dir: results/${experiment}/${mdp_name}/${now:%Y-%m-%d_%H-%M-%S}
