"""Rewards of the tracking MDP (paper eq. 8 and section 5.3).

With the relative tracking error e = (w - w^d) / w^d and the feeding level f,
every reward is  r = -(c0 e^2 + c1 |e|) - lam (c2 f^2 + c3 |f|)  with weights c:

    l2    : r = -(e^2)  - lam * f^2      c = (1, 0, 1, 0)
    l2_l1 : r = -(e^2)  - lam * |f|      c = (1, 0, 0, 1)
    l1    : r = -|e|    - lam * |f|      c = (0, 1, 0, 1)

The weights are numeric pytree leaves, so the three rewards of the paper's
Table 4 train in one compiled call.

Which weight and which reference day enter e is the environment's
``reward_timing`` (see ``TIMINGS``).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

Array = jax.Array

WEIGHTS = {"l2": (1.0, 0.0, 1.0, 0.0), "l2_l1": (1.0, 0.0, 0.0, 1.0), "l1": (0.0, 1.0, 0.0, 1.0)}
REWARDS = tuple(WEIGHTS)
# Which weight and reference day enter e on the step from day t to t + 1:
#   current : w_t     against w^d_t      (the paper, eq. 8: the weight of the state s_t)
#   next    : w_{t+1} against w^d_{t+1}  (the consequence of the action)
#   previous: w_t     against w^d_{t-1}  (the authors' public code; day 0 uses w^d_0)
TIMINGS = ("current", "next", "previous")


def tracking_error(w: Array, w_ref: Array) -> Array:
    """Relative tracking error (w - w^d) / w^d, dimensionless."""
    return (w - w_ref) / w_ref


def weights(kind: str) -> np.ndarray:
    """The weights c (4,) of a named reward."""
    if kind not in WEIGHTS:
        raise ValueError(f"unknown reward {kind!r}; allowed: {list(REWARDS)}")
    return np.asarray(WEIGHTS[kind], np.float32)


def reward(c: Array, e: Array, f: Array, lam: Array) -> Array:
    """Reward for tracking error ``e`` and feeding level ``f`` (broadcasting).

    Args:
      c: (4,) weights of e^2, |e|, f^2, |f| (see ``WEIGHTS``).
      e: relative tracking error.
      f: feeding level in (0, 1].
      lam: feed penalty weight lambda >= 0.
    """
    tracking = c[0] * e**2 + c[1] * jnp.abs(e)
    feeding = c[2] * f**2 + c[3] * jnp.abs(f)
    return -tracking - lam * feeding
