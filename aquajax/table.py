"""The Q-tables of a batch of R runs, and the other per-state arrays of the trainer, in one layout.

A batch's tables are one array ``q`` of shape (S, A, R), run index fastest:
entry (r, s, a) is ``q[s, a, r]``, at flat position ``(s * A + a) * R + r``.
All runs are on the same step at every step and their states are close, so
the gathers and the scatter of a step touch a small region of memory (this
measured about twice as fast as ``vmap`` over per-run (S, A) tables). The
trainer works on the flat view (``q.reshape(-1)``, free); the run axis is
last so that a batch shards over devices along it.

Per-state arrays of the stopping rule have shape (S, R) and the same
run-fastest order. Every function takes the flat view and the batch's ``R``.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from aquajax import qlearning

Array = jax.Array


def init(n_states: int, n_actions: int, max_feed_actions: Array, q_init: Array, q_init_max_feed: Array) -> Array:
    """Initial tables (S, A, R) from per-run initial values ``q_init``, ``q_init_max_feed`` (R,)."""
    table = lambda q0, q_max: qlearning.initial_table(n_states, n_actions, max_feed_actions, q0, q_max)  # noqa: E731
    return jax.vmap(table, out_axes=-1)(q_init, q_init_max_feed)


def per_run(q: Array) -> Array:
    """Tables (S, A, R) as (R, S, A)."""
    return jnp.moveaxis(q, -1, 0)


def entry(s: Array, a: Array, n_actions: int, n_runs: int) -> Array:
    """Flat position of entry (s, a) of each run, for ``s``, ``a`` of shape (..., R)."""
    return (s * n_actions + a) * n_runs + jnp.arange(n_runs)


def rows(q_flat: Array, s: Array, n_actions: int) -> Array:
    """Action values of states ``s`` (..., R) of each run -> (..., R, A)."""
    n_runs = s.shape[-1]
    return q_flat[(s[..., None] * n_actions + jnp.arange(n_actions)) * n_runs + jnp.arange(n_runs)[:, None]]


def gather(x_flat: Array, s: Array) -> Array:
    """Per-state values ``x[s, r]`` of a flat (S, R) array, for ``s`` of shape (..., R)."""
    n_runs = s.shape[-1]
    return x_flat[s * n_runs + jnp.arange(n_runs)]


def scatter(x_flat: Array, s: Array, value: Array) -> Array:
    """``x[s, r] = value`` on a flat (S, R) array (no two entries of ``s`` of a run may repeat)."""
    n_runs = s.shape[-1]
    return x_flat.at[s * n_runs + jnp.arange(n_runs)].set(value, mode="promise_in_bounds")


def set_entries(q_flat: Array, index: Array, value: Array) -> Array:
    """``q[index] = value`` for distinct flat positions ``index``."""
    return q_flat.at[index].set(value, mode="promise_in_bounds")


def scatter_mean(q_flat: Array, counts: Array, index: Array, value: Array, mask: Array) -> tuple[Array, Array]:
    """``q[index] += value`` where several writes to one entry add their mean, not their sum.

    ``counts`` is an all-zero scratch array shaped like ``q_flat``: the masked
    writes are counted into it, read back, and cleared again (three
    scatter/gathers of ``index.size`` elements instead of a pairwise
    comparison). Returns the new table and the cleared scratch.
    """
    counts = qlearning.scatter_add(counts, index, mask.astype(jnp.float32))
    seen = counts[index]
    counts = counts.at[index].set(0.0, mode="promise_in_bounds")
    update = jnp.where(mask, value / jnp.maximum(seen, 1.0), 0.0)
    return qlearning.scatter_add(q_flat, index, update), counts


def greedy(q: Array) -> Array:
    """Greedy action of every state of every run: (S, A, R) -> (S, R), int32."""
    return qlearning.row_argmax(q, axis=1)
