# Simulated farms: weekly weighings of 30 fish (CV 15 %), drawn coefficients and water (disturbance=all).
version: 1
description: 64 simulated farms, weekly weighings of 30 fish, CV 15 %, disturbance=all
train: []
judge: {kind: farms, disturbance: all, farms: 64, every: 7, n_weighed: 30, cv: 0.15, seed: 0}
