# Farms whose fish grow by the Wisconsin bioenergetics model while the policies plan with Yang's.
version: 1
description: the weekly farm task, the fish growing by the bioenergetics model (tilapia_fb4), the planner Yang's
train: []
judge: {kind: farms, disturbance: all, farms: 64, every: 7, n_weighed: 30, cv: 0.15, seed: 0, truth: tilapia_fb4}
