"""Rewards of the tracking MDP (paper eq. 8 and section 5.3).

With the relative tracking error e = (w - w^d) / w^d and the feeding level f:

    l2    : r = -(e^2)  - lam * f^2
    l2_l1 : r = -(e^2)  - lam * |f|
    l1    : r = -|e|    - lam * |f|

Which weight enters e (the state's weight before the step, as in the paper, or
the weight after the step) is the environment's ``reward_timing``.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

Array = jax.Array

REWARDS = ("l2", "l2_l1", "l1")
TIMINGS = ("current", "next")


def tracking_error(w: Array, w_ref: Array) -> Array:
    """Relative tracking error (w - w^d) / w^d, dimensionless."""
    return (w - w_ref) / w_ref


def reward(kind: str, e: Array, f: Array, lam: Array) -> Array:
    """Reward for tracking error ``e`` and feeding level ``f`` (broadcasting).

    Args:
      kind: "l2", "l2_l1" or "l1" (static).
      e: relative tracking error.
      f: feeding level in (0, 1].
      lam: feed penalty weight lambda >= 0.
    """
    if kind == "l2":
        return -(e**2) - lam * f**2
    if kind == "l2_l1":
        return -(e**2) - lam * jnp.abs(f)
    if kind == "l1":
        return -jnp.abs(e) - lam * jnp.abs(f)
    raise ValueError(f"unknown reward {kind!r}; allowed: {list(REWARDS)}")
