"""Baselines that say how good a learned feeding policy is, under the same model and reward.

- :mod:`~aquajax.baselines.control`: the open-loop oracle (optimal schedule by
  L-BFGS through the growth model) and model predictive control;
- :mod:`~aquajax.baselines.dp`: value iteration on the learner's own table MDP,
  and backward induction on a fine weight grid;
- :mod:`~aquajax.baselines.farm`: a printed farm feeding table and the constant
  ration that reaches the target weight;
- :mod:`~aquajax.baselines.feedback`: the table's shape rescaled by weekly weighings,
  no model (farm practice with a scale);
- :mod:`~aquajax.baselines.inverse`: the one-step model inverse from the weight
  measured each day;
- :mod:`~aquajax.baselines.suite`: all of them for a run's grid points.
"""

from aquajax.baselines import control, dp, farm, feedback, inverse, suite

__all__ = ["control", "dp", "farm", "feedback", "inverse", "suite"]
