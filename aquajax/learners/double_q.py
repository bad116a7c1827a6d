"""Double Q-learning (van Hasselt 2010): two tables, each learning with the other's value.

Every step a fair coin (the learner's one draw per env step, ``Learner.draws``) picks the table
that learns; with coin < 1/2 it is A:

    A(s, a) <- A(s, a) + alpha [r + discount * B(s', argmax_a' A(s', a')) - A(s, a)]

and otherwise B, with A and B swapped. Choosing the next action by one table and valuing it by
the other removes the upward bias of Q-learning's max over noisy estimates. The policy acts
(epsilon-)greedily on A + B: the state's ``q`` is their mean (A + B) / 2, whose greedy actions
are the sum's (halving is exact), kept at every entry written, so the trainer's stopping rule,
the evaluation and the saved tables read it as any learner's table, on the scale of one table.
Both tables start at the initial table.

- **One env per run**: one entry of one table, and so one row of ``q``, changes per step: the
  learner returns :class:`~aquajax.learners.base.Written` for the incremental stopping rule.
- **Several envs per run**: each env tosses its own coin; the envs writing one entry of one table
  move it by the mean of their steps (:func:`aquajax.tabular.table.scatter_mean`).
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp

from aquajax.learners.base import (
    AgentParams,
    Learner,
    Shape,
    Transition,
    epsilon_greedy_act,
    greedy_after,
    greedy_cursor,
)
from aquajax.learners.base import GreedyCursor as Cursor
from aquajax.tabular import kernels, qlearning, table

Array = jax.Array
LABEL = "double Q"  # its name on the console and in reports
SETTINGS: dict = {}  # no learner.* settings: the agent.* hyperparameters, and the coin


class Tables(NamedTuple):
    q: Array  # (S, R, A), (A + B) / 2: what the greedy policy reads
    a: Array  # (S, R, A), table A
    b: Array  # (S, R, A), table B


def make(shape: Shape) -> Learner:
    """Double Q-learning for ``shape``."""
    n_actions, n_envs = shape.n_actions, shape.n_envs

    def init(q0: Array) -> Tables:
        return Tables(q=q0, a=q0, b=q0)  # (q0 + q0) / 2 is q0

    def start(state: Tables, s0: Array) -> Cursor:
        return greedy_cursor(state.q, s0, n_actions, n_envs)

    def update(state: Tables, cursor: Cursor, tr: Transition, agent: AgentParams, learn: Array):
        """The coin's table moves toward r + discount * (the other's value at its own argmax)."""
        q, a, b, n_runs = state.q.reshape(-1), state.a.reshape(-1), state.b.reshape(-1), state.q.shape[1]
        to_a = tr.u[..., 0] < 0.5  # (E, R): table A learns
        rows_a, rows_b = table.rows(a, tr.s_next, n_actions), table.rows(b, tr.s_next, n_actions)
        target = qlearning.td_target(tr.r, tr.discount, cross_value(rows_a, rows_b, to_a))
        index = table.entry(tr.s, tr.a, n_actions, n_runs)
        a_sa, b_sa = a.at[index].get(mode="promise_in_bounds"), b.at[index].get(mode="promise_in_bounds")
        a, scratch = table.move_entries(a, cursor.scratch, index, a_sa, agent.alpha, target - a_sa, learn & to_a,
                                        n_envs)
        b, scratch = table.move_entries(b, scratch, index, b_sa, agent.alpha, target - b_sa, learn & ~to_a, n_envs)
        mean = (a.at[index].get(mode="promise_in_bounds") + b.at[index].get(mode="promise_in_bounds")) * 0.5
        q = q.at[index].set(mean, mode="promise_in_bounds")  # envs on one entry write the same mean
        next_before = kernels.row_argmax((rows_a + rows_b) * 0.5)  # the rows of q, bit for bit
        greedy_next, written = greedy_after(q, tr, n_actions, cursor.greedy, next_before)
        new = Tables(q=q.reshape(state.q.shape), a=a.reshape(state.q.shape), b=b.reshape(state.q.shape))
        return new, Cursor(greedy=greedy_next, scratch=scratch), written

    return Learner(init=init, start=start, act=epsilon_greedy_act(shape), update=update,
                   greedy=lambda state: table.greedy(state.q), draws=1)


def cross_value(rows_a: Array, rows_b: Array, to_a: Array) -> Array:
    """Each env's next-state value for the table that learns: B at A's greedy action where ``to_a``
    (E, R), else A at B's; from the next states' rows of A and B, ``rows_a``, ``rows_b`` (E, R, A)."""
    b_at_a = jnp.take_along_axis(rows_b, kernels.row_argmax(rows_a)[..., None], axis=-1)[..., 0]
    a_at_b = jnp.take_along_axis(rows_a, kernels.row_argmax(rows_b)[..., None], axis=-1)[..., 0]
    return jnp.where(to_a, b_at_a, a_at_b)
