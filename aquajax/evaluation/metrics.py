"""Tracking and feeding metrics of the paper (section 5.2), batched over runs.

For an achieved trajectory w_i and the reference w^d_i over the N culture days
(both including the stocking day):

    total food = sum of the daily rations, g per fish
    FCR        = total food / (final weight - initial weight)   (NaN, undefined, without a gain)
    MAPE       = 100 * mean_i |w_i - w^d_i| / w_i     (%, the paper divides by the achieved w)
    MAPE_ref   = 100 * mean_i |w_i - w^d_i| / w^d_i   (%, the usual definition, reported beside it)
    MAE        = mean_i |w_i - w^d_i|,  RMSE = sqrt(mean_i (w_i - w^d_i)^2), g

All functions take arrays with any leading batch axes and reduce the last (day) axis.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

Array = jax.Array

METRICS = ("mape", "mape_ref", "mae", "rmse", "total_food", "final_weight", "fcr")


def mape(w: Array, w_ref: Array) -> Array:
    """Paper's MAPE in %, dividing by the achieved weight ``w``."""
    return 100.0 * jnp.mean(jnp.abs(w - w_ref) / w, axis=-1)


def mape_ref(w: Array, w_ref: Array) -> Array:
    """MAPE in %, dividing by the reference weight."""
    return 100.0 * jnp.mean(jnp.abs(w - w_ref) / w_ref, axis=-1)


def mae(w: Array, w_ref: Array) -> Array:
    """Mean absolute error, g."""
    return jnp.mean(jnp.abs(w - w_ref), axis=-1)


def rmse(w: Array, w_ref: Array) -> Array:
    """Root mean squared error, g."""
    return jnp.sqrt(jnp.mean((w - w_ref) ** 2, axis=-1))


def fcr(total_food: Array, w_initial: Array, w_final: Array) -> Array:
    """Feed conversion ratio: feed given / weight gained (dimensionless).

    Undefined, and NaN, where the fish did not gain weight (``w_final <= w_initial``):
    never a negative or infinite ratio. Jittable (no data-dependent branch); the
    output files write it as ``null`` with the reason (:func:`aquajax.reporting.io.metric_summary`).
    """
    gain = w_final - w_initial
    grew = gain > 0
    return jnp.where(grew, total_food / jnp.where(grew, gain, 1.0), jnp.nan)


def summary(w: Array, w_ref: Array, rations: Array) -> dict[str, Array]:
    """All metrics of ``METRICS`` for trajectories.

    Args:
      w: (..., N) achieved weight per day, g (``w[..., 0]`` the stocking weight).
      w_ref: (..., N) or (N,) reference weight per day, g.
      rations: (..., N - 1) feed given on each decision step, g per fish.
    """
    total = jnp.sum(rations, axis=-1)
    return {
        "mape": mape(w, w_ref),
        "mape_ref": mape_ref(w, w_ref),
        "mae": mae(w, w_ref),
        "rmse": rmse(w, w_ref),
        "total_food": total,
        "final_weight": w[..., -1],
        "fcr": fcr(total, w[..., 0], w[..., -1]),
    }
