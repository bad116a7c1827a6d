"""Discretisation of the physical observation (weight, day) into a state index.

The paper's state is the pair (weight bin, time bin) with resolutions dw (g)
and dt (days). Weight bins start at ``w_min`` (the stocking weight by default)
and are ``dw`` wide; the top bin starts at the first edge at or above
``w_max`` (``w_min + ceil((w_max - w_min) / dw) * dw``: 406.24 g for the
thailand reference's 6.24 g, dw 10 and w_max 400) and is open-ended, and
weights below ``w_min`` fall in the first. Time bins are ``dt`` steps wide;
steps past the culture period fall in the last time bin. The flat state index
is ``t_bin * n_wbins + w_bin``.

The functions below take either a :class:`Discretiser` (one static grid) or a
:class:`GridParams` (the same fields as arrays, one grid per run: the trainer
runs batches of different resolutions on one padded table).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import jax
import jax.numpy as jnp

from aquajax.sim.env import Harvest

Array = jax.Array


class Discretiser(NamedTuple):
    """Static description of the state grid (hashable)."""

    dw: float  # weight resolution, g
    dt: int  # time resolution, steps (days)
    w_min: float  # lower edge of the first weight bin, g
    n_wbins: int  # number of weight bins
    n_tbins: int  # number of time bins

    @property
    def n_states(self) -> int:
        return self.n_wbins * self.n_tbins


class GridParams(NamedTuple):
    """A :class:`Discretiser` as numeric leaves, one value per run (shape (R,) each)."""

    dw: jax.Array  # float32, g
    dt: jax.Array  # int32, steps
    w_min: jax.Array  # float32, g
    n_wbins: jax.Array  # int32
    n_tbins: jax.Array  # int32


def as_params(grid: Discretiser, n_runs: int) -> GridParams:
    """``grid`` repeated for ``n_runs`` runs."""
    full = lambda x, dtype: jnp.full((n_runs,), x, dtype)  # noqa: E731
    return GridParams(dw=full(grid.dw, jnp.float32), dt=full(grid.dt, jnp.int32),
                      w_min=full(grid.w_min, jnp.float32), n_wbins=full(grid.n_wbins, jnp.int32),
                      n_tbins=full(grid.n_tbins, jnp.int32))


def make(dw: float, dt: int, w_min: float, w_max: float, horizon: int) -> Discretiser:
    """Grid of bins ``dw`` g wide over [w_min, w_max] and ``dt`` days wide over 0..horizon.

    The weight grid has ceil((w_max - w_min) / dw) + 1 bins, so that the top one
    (open-ended) starts at the first edge at or above ``w_max``; the time grid has horizon // dt + 1 bins (the
    last holds the terminal step).
    """
    if not (math.isfinite(dw) and dw > 0):
        raise ValueError(f"discretise.dw={dw} must be a positive number of grams")
    if not (float(dt).is_integer() and dt >= 1):
        raise ValueError(f"discretise.dt={dt} must be a whole number of days >= 1")
    if not w_max > w_min > 0:
        raise ValueError(f"need 0 < w_min < w_max, got w_min={w_min}, w_max={w_max}")
    if horizon < 1:
        raise ValueError(f"horizon={horizon} must be >= 1 step")
    n_wbins = math.ceil((w_max - w_min) / dw) + 1
    n_tbins = int(horizon) // int(dt) + 1
    return Discretiser(float(dw), int(dt), float(w_min), n_wbins, n_tbins)


def weight_bin(w: Array, grid: Discretiser) -> Array:
    """Weight bin index in [0, n_wbins), int32."""
    idx = jnp.floor((w - grid.w_min) / grid.dw).astype(jnp.int32)
    return jnp.clip(idx, 0, grid.n_wbins - 1)


def time_bin(t: Array, grid: Discretiser) -> Array:
    """Time bin index in [0, n_tbins), int32, for integer step ``t`` >= 0.

    ``t`` and ``dt`` are not negative, so the truncating division is the floor: ``//`` would add a
    remainder and a sign correction (two more kernels in the trainer's step)."""
    t, dt = jnp.broadcast_arrays(jnp.asarray(t, jnp.int32), jnp.asarray(grid.dt, jnp.int32))
    return jnp.minimum(jax.lax.div(t, dt), grid.n_tbins - 1).astype(jnp.int32)


def state_index(w: Array, t: Array, grid: Discretiser) -> Array:
    """Flat state index ``t_bin * n_wbins + w_bin``, int32."""
    return time_bin(t, grid) * grid.n_wbins + weight_bin(w, grid)


def harvest(grid: Discretiser | GridParams) -> Harvest:
    """The environment's ``last_bins`` episode end on ``grid``: the last time and weight bin.

    ``aquajax.sim.env.harvested(w, t, harvest(grid))`` is True exactly where
    ``state_index(w, t, grid)`` is the grid's last state of its last time bin.
    """
    as_array = lambda x, dtype: jnp.asarray(x, dtype)  # noqa: E731
    return Harvest(w_min=as_array(grid.w_min, jnp.float32), dw=as_array(grid.dw, jnp.float32),
                   w_bin=as_array(grid.n_wbins, jnp.float32) - 1,
                   t_step=(as_array(grid.n_tbins, jnp.int32) - 1) * as_array(grid.dt, jnp.int32))
