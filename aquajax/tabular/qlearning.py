"""Tabular Q-learning pieces (paper eq. 12-14, Algorithm 1).

One-transition maths in the style of rlax (rank-checked, batched by the caller
with ``vmap``; the elementwise pieces take any matching shapes), the exploration
schedule as a function of the episode count, and the table write as a scatter on
a flat table. The learners of :mod:`aquajax.learners` are built from these.

- TD error: delta = r + discount * max_a' Q(s', a') - Q(s, a); the update is
  Q(s, a) += alpha * delta.
- Exploration (eq. 14 with its sign typo fixed): the probability of acting
  greedily in episode i is 1 - eps0 * exp(-i / t_eps).
- Greedy policy: argmax over actions; ties go to the lowest action index.
"""

from __future__ import annotations

import chex
import jax
import jax.numpy as jnp

from aquajax.sim import exactmath
from aquajax.tabular.kernels import row_argmax, row_max

Array = jax.Array


def td_error(q_tm1: Array, a_tm1: Array, r_t: Array, discount_t: Array, q_t: Array) -> Array:
    """Q-learning TD error for one transition.

    Args:
      q_tm1: (A,) action values at the state acted in.
      a_tm1: () action taken.
      r_t: () reward received.
      discount_t: () gamma, or 0 at a terminal transition.
      q_t: (A,) action values at the next state.
    """
    chex.assert_rank([q_tm1, a_tm1, r_t, discount_t, q_t], [1, 0, 0, 0, 1])
    return td_target(r_t, discount_t, row_max(q_t)) - q_tm1[a_tm1]


def td_target(r_t: Array, discount_t: Array, v_t: Array) -> Array:
    """The bootstrapped target r + discount * v of a transition whose next state is worth ``v_t``
    (elementwise: any matching shapes)."""
    return r_t + discount_t * v_t


def toward(q_sa: Array, target: Array, alpha: Array) -> Array:
    """The table entry ``q_sa`` moved a step ``alpha`` toward ``target`` (eq. 12; elementwise)."""
    return q_sa + alpha * (target - q_sa)


def greedy_probability(episode: Array, eps0: Array, t_eps: Array) -> Array:
    """Probability of acting greedily in ``episode``: 1 - eps0 * exp(-episode / t_eps).

    The exp is :func:`aquajax.sim.exactmath.exp`: ``jnp.exp`` of a batch of 5 runs rounds differently
    from a batch of 8, and one ulp here moves an explored action once in a while."""
    return 1.0 - eps0 * exactmath.exp(-episode / t_eps)


def epsilon_greedy(q_s: Array, u: Array, p_greedy: Array) -> Array:
    """Action from one uniform draw ``u`` in [0, 1).

    ``u < p_greedy`` acts greedily; otherwise the same draw, rescaled to [0, 1)
    on the exploring branch, picks a uniformly random action. One draw per
    decision is enough because, given exploration, u is uniform on [p, 1).

    Args:
      q_s: (A,) action values of the current state.
      u: () uniform draw.
      p_greedy: () probability of acting greedily.
    """
    chex.assert_rank([q_s, u, p_greedy], [1, 0, 0])
    return explore_or(row_argmax(q_s), u, p_greedy, q_s.shape[-1])


def explore_or(greedy_action: Array, u: Array, p_greedy: Array, n_actions: int) -> Array:
    """:func:`epsilon_greedy` given the greedy action (any matching shapes, elementwise)."""
    explore = jnp.floor((u - p_greedy) / (1.0 - p_greedy) * n_actions).astype(jnp.int32)
    explore = jnp.clip(explore, 0, n_actions - 1)
    return jnp.where(u < p_greedy, greedy_action, explore)


def initial_table(
    n_states: int, n_actions: int, max_feed_actions: Array, q_init: Array, q_init_max_feed: Array
) -> Array:
    """Initial Q-table (S, A): ``q_init`` everywhere, plus ``q_init_max_feed`` on the
    actions that apply the largest feeding level (the authors' code uses 0 and 1)."""
    row = q_init + q_init_max_feed * max_feed_actions.astype(jnp.float32)
    return jnp.broadcast_to(row, (n_states, n_actions)).astype(jnp.float32)


def scatter_add(table: Array, index: Array, value: Array) -> Array:
    """``table[index] += value`` on a flat table; repeated indices accumulate."""
    return table.at[index].add(value, mode="promise_in_bounds")
