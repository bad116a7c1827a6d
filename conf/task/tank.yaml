# The paper's tank task (Fig. 6): feeding and water temperature, on the nominal model.
version: 1
description: the paper's tank task (Fig. 6) on the nominal model
train: [+experiment=paper_fig6_tank]
judge: {kind: cages, disturbance: none, cages: 1, seed: 0}
