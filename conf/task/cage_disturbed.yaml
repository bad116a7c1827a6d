# The cage task's policies on cages drawn from every disturbance (temperature, DO, UIA, h, kmin, stocking).
version: 1
description: the cage task's policies on 1024 cages of disturbance=all
train: []
judge: {kind: cages, disturbance: all, cages: 1024, seed: 0}
