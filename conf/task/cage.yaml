# The paper's cage task (section 5.1): the nominal Yang model, every policy on the nominal cage.
version: 1
description: the paper's cage task on the nominal model
train: []
judge: {kind: cages, disturbance: none, cages: 1, seed: 0}
