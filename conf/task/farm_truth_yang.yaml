# The reverse: the policies plan with the bioenergetics model, the fish grow by Yang's thailand preset.
version: 1
description: the weekly farm task, the planner the bioenergetics model (tilapia_fb4), the fish growing by Yang's
train: [growth=tilapia_fb4]
judge: {kind: farms, disturbance: all, farms: 64, every: 7, n_weighed: 30, cv: 0.15, seed: 0, truth: thailand}
