# The cage task's policies in water with a seasonal swing of 1.2 C that training never saw.
version: 1
description: the cage task's policies on 1024 cages with a 1.2 C seasonal temperature swing
train: []
judge: {kind: cages, disturbance: temperature, scenario: {seasonal_amplitude: 1.2}, cages: 1024, seed: 7}
