"""The Q-tables of a batch of R runs, and the other per-state arrays of the trainer, in one layout.

A batch's tables are one array ``q`` of shape (S, R, A): entry (r, s, a) is
``q[s, r, a]``, at flat position ``(s * R + r) * A + a``. A row (the A action
values of one state of one run) is contiguous, so a step's read of it is one
slice copy, and the rows of all runs for one state sit side by side: all runs
are on the same step at every step and their states are close, so the reads
and writes of a step touch a small region of memory. (Measured back to back
on one device, 4096 cage or 240 tank runs: 20 % faster than the run-fastest
(S, A, R) layout for 6 cage actions, the same for 49 tank actions.) The
trainer works on the flat view (``q.reshape(-1)``, free).

Per-state arrays of the stopping rule have shape (S, R).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from aquajax.tabular import kernels, qlearning

Array = jax.Array


def init(n_states: int, n_actions: int, max_feed_actions: Array, q_init: Array, q_init_max_feed: Array) -> Array:
    """Initial tables (S, R, A) from per-run initial values ``q_init``, ``q_init_max_feed`` (R,)."""
    table = lambda q0, q_max: qlearning.initial_table(n_states, n_actions, max_feed_actions, q0, q_max)  # noqa: E731
    return jax.vmap(table, out_axes=1)(q_init, q_init_max_feed)


def per_run(q: Array) -> Array:
    """Tables (S, R, A) as (R, S, A)."""
    return jnp.moveaxis(q, 1, 0)


def entry(s: Array, a: Array, n_actions: int, n_runs: int) -> Array:
    """Flat position of entry (s, a) of each run, for ``s``, ``a`` of shape (..., R)."""
    return (s * n_runs + jnp.arange(n_runs)) * n_actions + a


def rows(q_flat: Array, s: Array, n_actions: int) -> Array:
    """Action values of states ``s`` (..., R) of each run -> (..., R, A)."""
    n_runs = s.shape[-1]
    return q_flat.reshape(-1, n_actions).at[s * n_runs + jnp.arange(n_runs)].get(mode="promise_in_bounds")


def gather(x_flat: Array, s: Array) -> Array:
    """Per-state values ``x[s, r]`` of a flat (S, R) array, for ``s`` of shape (..., R)."""
    n_runs = s.shape[-1]
    return x_flat.at[s * n_runs + jnp.arange(n_runs)].get(mode="promise_in_bounds")


def scatter(x_flat: Array, s: Array, value: Array) -> Array:
    """``x[s, r] = value`` on a flat (S, R) array (no two entries of ``s`` of a run may repeat)."""
    n_runs = s.shape[-1]
    return x_flat.at[s * n_runs + jnp.arange(n_runs)].set(value, mode="promise_in_bounds")


def set_entries(q_flat: Array, index: Array, value: Array) -> Array:
    """``q[index] = value`` for distinct flat positions ``index``."""
    return q_flat.at[index].set(value, mode="promise_in_bounds")


def scatter_mean(q_flat: Array, counts: Array, index: Array, value: Array, mask: Array) -> tuple[Array, Array]:
    """``q[index] += value`` where several writes to one entry add their mean, not their sum.

    ``counts`` is an all-zero scratch array shaped like ``q_flat``: the masked writes
    are counted into it, read back, and taken out again (three scatter/gathers of
    ``index.size`` elements instead of a pairwise comparison). The clearing write
    depends on the counts read, so that XLA updates the scratch in place rather than
    copying it. Returns the new table and the cleared scratch.
    """
    once = mask.astype(jnp.float32)
    counts = qlearning.scatter_add(counts, index, once)
    seen = counts.at[index].get(mode="promise_in_bounds")
    counts = qlearning.scatter_add(counts, index, -jnp.minimum(once, seen))  # seen >= 1 where masked
    update = jnp.where(mask, value / jnp.maximum(seen, 1.0), 0.0)
    return qlearning.scatter_add(q_flat, index, update), counts


def move_entries(q_flat: Array, scratch: Array, index: Array, q_old: Array, alpha: Array, error: Array,
                 mask: Array, n_envs: int) -> tuple[Array, Array]:
    """``q[index] += alpha * error`` where ``mask``, for the entries ``index`` (..., E, R) of a step
    of ``n_envs`` envs per run, whose values are ``q_old`` (same shape).

    One env per run: the masked-in entries of a run must be distinct; each is set to
    ``q_old + alpha * error``, the expression of :func:`qlearning.toward` (XLA:CPU contracts it to
    one fused multiply-add, as in the Q-learner, where a scatter-add of ``alpha * error`` would
    round twice). Several: the masked-in steps of the envs writing one entry add their mean
    (:func:`scatter_mean`, with its all-zero ``scratch`` shaped like ``q_flat``). Returns the
    table and the scratch.
    """
    if n_envs == 1:
        at = jnp.where(mask, index, q_flat.size)  # out of bounds: dropped
        return q_flat.at[at].set(q_old + alpha * error, mode="drop"), scratch
    return scatter_mean(q_flat, scratch, index, alpha * error, mask)


def greedy(q: Array) -> Array:
    """Greedy action of every state of every run: (S, R, A) -> (S, R), int32."""
    return kernels.row_argmax(q, axis=-1)
