"""XLA:CPU tuning of the tabular hot path, in one place, each trick with the measurement behind it.

Nothing here changes a result: every function computes what its plain ``jnp`` form computes
(row reductions: ``jnp.max`` / ``jnp.argmax`` with the first index among ties; copies: the
identity). They exist because XLA:CPU compiles the trainer's step (a few dozen kernels of a few
microseconds each) faster in these forms. Removing one changes speed, never results; measure
with ``aquajax-bench`` before and after.

- **Unrolled row reductions** (:func:`row_max`, :func:`row_argmax_max`): below
  :data:`REDUCE_FROM` actions, a chain of elementwise maxima, which XLA:CPU fuses into the loop
  that reads the row (its reductions are separate kernels, and an argmax one is scalar). In
  traces of the trainer's step (one device) the chains took 110 us against 240 us for the
  reductions on 1024 rows of 49 tank actions; for 11 cage actions the two were within the noise
  (1.5e7 against 1.2e7-2.1e7 env-steps/s, 1024 runs, 2 devices). More than 64 actions: untested.
  The row mean (:func:`row_mean`, expected SARSA's) likewise, summed in action order (the one
  function here whose last bit may differ from its ``jnp`` form): 4 cage runs of 11 actions pinned
  to one core, 0.68 s per 100 episodes against 1.13 s with ``jnp.mean``.
- **Computed once** (:func:`computed_once`): XLA:CPU fuses cheap elementwise producers (the env
  step) into each consumer, and recomputes them per element of a consumer that reads them many
  times (a scatter, a gather of rows); an ``optimization_barrier`` does not stop it (the CPU
  compiler removes it first). A scatter is a kernel of its own, so copying ``x`` into a fresh
  array by one materialises it. Measured pinned to one core, 32 cage runs of 64 envs: the next
  weight, reward and state copied, 1.43e7-1.58e7 env-steps/s against 1.36e7-1.38e7; the action
  copied as well, 1.81e7-1.82e7 against 1.43e7-1.45e7. One env per run: within the noise at 512
  to 4096 runs, and 15 of the step's 56 kernels at 40 tank runs, so only several envs per run copy
  (:func:`once_per_step`).
- **Read back from** (:data:`READ_BACK_FROM`): from this many actions on, the Q-learner reads
  the rescanned row's greedy action back from the greedy table it has just written, instead of
  using the rescan directly: XLA:CPU fuses the rescan (an unrolled chain over the row) into
  each of its consumers, and the scatter materialises it once. Measured pinned to one core
  (2048 cage or 512 tank runs, one env each): 49 tank actions 1.0e7 against 7.3e6 env-steps/s,
  11 cage actions 1.32e7 against 1.24e7, 6 cage actions 1.47e7 against 1.58e7-1.62e7.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

Array = jax.Array

REDUCE_FROM = 64
READ_BACK_FROM = 8


def row_max(q: Array) -> Array:
    """max over the last (action) axis, as ``jnp.max(q, -1)``."""
    if q.shape[-1] >= REDUCE_FROM:
        return jnp.max(q, axis=-1)
    best = q[..., 0]
    for i in range(1, q.shape[-1]):
        best = jnp.maximum(best, q[..., i])
    return best


def row_mean(q: Array) -> Array:
    """mean over the last (action) axis, as ``jnp.mean(q, -1)`` but summed in action order (unrolled
    like :func:`row_max`), which may round the last bit differently from XLA's reduction."""
    if q.shape[-1] >= REDUCE_FROM:
        return jnp.mean(q, axis=-1)
    total = q[..., 0]
    for i in range(1, q.shape[-1]):
        total = total + q[..., i]
    return total / q.shape[-1]


def row_argmax(q: Array, axis: int = -1) -> Array:
    """argmax over ``axis`` (first index among ties), int32."""
    return row_argmax_max(q, axis)[0]


def row_argmax_max(q: Array, axis: int = -1) -> tuple[Array, Array]:
    """(argmax, max) over ``axis`` in one pass, as :func:`row_argmax` and :func:`row_max`."""
    axis = axis % q.ndim
    if q.shape[axis] >= REDUCE_FROM:
        return jnp.argmax(q, axis=axis).astype(jnp.int32), jnp.max(q, axis=axis)
    take = lambda i: jax.lax.index_in_dim(q, i, axis, keepdims=False)  # noqa: E731
    best, arg = take(0), jnp.zeros(q.shape[:axis] + q.shape[axis + 1:], jnp.int32)
    for i in range(1, q.shape[axis]):
        better = take(i) > best
        best = jnp.where(better, take(i), best)
        arg = jnp.where(better, jnp.int32(i), arg)
    return arg, best


def computed_once(x: Array) -> Array:
    """``x``, materialised once per step rather than recomputed inside every kernel that reads it."""
    flat = x.reshape(-1)
    copy = jnp.zeros_like(flat).at[jnp.arange(flat.size)].set(flat, mode="promise_in_bounds", unique_indices=True)
    return copy.reshape(x.shape)


def once_per_step(n_envs: int):
    """:func:`computed_once` for a step of ``n_envs`` envs per run (several), else the identity."""
    return computed_once if n_envs > 1 else (lambda x: x)


def read_back(n_actions: int) -> bool:
    """Whether a learner with ``n_actions`` actions reads its rescanned greedy action back from
    the greedy table (:data:`READ_BACK_FROM`)."""
    return n_actions >= READ_BACK_FROM
