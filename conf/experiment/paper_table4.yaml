# @package _global_
# Paper Table 4 (tanks on land): discretisation dw x dt, by reward L2, L2&L1, L1.
#   aquajax-train +experiment=paper_table4 [mdp=tracking|literal|authors_code]
# One job per (dw, dt) (shape-setting); the three rewards x seeds train in one call.
defaults:
  - override /system: tank
experiment: paper_table4
train:
  episodes: 30000          # Table 3: 30000 episodes for tanks
  seeds: 10
grid:
  reward.kind: [l2, l2_l1, l1]
hydra:
  mode: MULTIRUN
  run:                     # one directory per invocation; results/<experiment>/<mdp>/latest points at the newest
    dir: results/${experiment}/${mdp_name}/${now:%Y-%m-%d_%H-%M-%S}
  sweeper:
    params:
      discretise.dw: 10,15
      discretise.dt: 7,10
  sweep:
    dir: ${hydra.run.dir}  # so that hydra.run.dir=... is honoured here too
    subdir: dw${discretise.dw}_dt${discretise.dt}
