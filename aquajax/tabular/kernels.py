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
  (:func:`once_per_step`) the reward, state and action. The next weight is copied with any number
  of envs (:func:`aquajax.training.train._step`): since the growth model's exp and log are
  :mod:`aquajax.sim.exactmath`'s elementwise polynomials, XLA fused them into each of the four or five
  kernels reading the next weight or state; copied once, 2048 cage runs pinned to one core train
  1.06e7-1.32e7 env-steps/s against 4.5e6-5.0e6, 32 tank runs 4.1e6-4.7e6 against 2.4e6-2.7e6.
  With several envs the copies are reductions (:func:`reduced_once`: one kernel each, where the
  scatter takes three): 32 cage runs of 64 envs pinned to one core 2.2e7-3.1e7 env-steps/s against
  0.9e7-1.0e7 with scatters; the step of 4 envs 31 kernels instead of 45. With one env the
  reduction is slower (2048 cage runs 4.9e6-7.8e6 against 1.36e7-1.40e7: XLA:CPU does not
  vectorise the growth model fused into it), so the next weight stays a scatter there. The two
  round the growth model's last bit apart in places (XLA:CPU's fused multiply-adds depend on the
  kernel): the reduction gives the bits of the version before these copies everywhere tried, the
  scatter in all but ``mdp=literal learner=q_learning`` with one env (docs/performance.md). The
  scatter's indices come from outside the step's loop (``index``: XLA:CPU made the ``arange``
  afresh every step): one kernel fewer (the one-env cage step 34 -> 33).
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


def computed_once(x: Array, index: Array | None = None) -> Array:
    """``x``, materialised once per step rather than recomputed inside every kernel that reads it
    (a scatter into a fresh array). ``index``: ``arange(x.size)``, made outside the step's loop
    (else the step makes it: one more kernel)."""
    flat = x.reshape(-1)
    index = jnp.arange(flat.size) if index is None else index
    copy = jnp.zeros_like(flat).at[index].set(flat, mode="promise_in_bounds", unique_indices=True)
    return copy.reshape(x.shape)


def reduced_once(x: Array) -> Array:
    """``x``, materialised once per step by a reduction: the maximum of ``x`` and the lowest value
    of its dtype (``x`` itself, NaN included). One kernel where :func:`computed_once` takes three
    (the fresh array, the scatter's indices, the scatter), but XLA:CPU does not vectorise it."""
    low = -jnp.inf if jnp.issubdtype(x.dtype, jnp.floating) else jnp.iinfo(x.dtype).min
    return jnp.max(jnp.stack([x, jnp.full_like(x, low)]), axis=0)


def once_per_step(n_envs: int):
    """:func:`reduced_once` for a step of ``n_envs`` envs per run (several), else the identity."""
    return reduced_once if n_envs > 1 else (lambda x: x)


def next_weight_once(n_envs: int, index: Array | None = None):
    """How the trainer materialises the next weight: :func:`computed_once` (with ``index``) with
    one env per run (vectorised: the growth model is most of its work), :func:`reduced_once` with
    several."""
    return (lambda x: computed_once(x, index)) if n_envs == 1 else reduced_once


def read_back(n_actions: int) -> bool:
    """Whether a learner with ``n_actions`` actions reads its rescanned greedy action back from
    the greedy table (:data:`READ_BACK_FROM`)."""
    return n_actions >= READ_BACK_FROM
