"""Judging a policy: greedy and control rollouts on the env (``evaluate``) and the paper's
metrics of a trajectory (``metrics``: MAPE, MAE, RMSE, FCR, food, final weight), and the shield
that keeps a table's action inside a band around the reference (``shielding``)."""
