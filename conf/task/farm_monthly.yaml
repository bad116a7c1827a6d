# The weekly farm task weighed once a month.
version: 1
description: 64 simulated farms, monthly weighings of 30 fish, CV 15 %, disturbance=all
train: []
judge: {kind: farms, disturbance: all, farms: 64, every: 28, n_weighed: 30, cv: 0.15, seed: 0}
