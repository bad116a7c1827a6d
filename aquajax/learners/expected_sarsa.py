"""Expected SARSA (van Seijen et al. 2009; Sutton and Barto 2018, section 6.6).

The target values the next state by the expectation of Q(s', .) under the policy the episode acts
by: epsilon-greedy, greedy with probability p (``Transition.p_greedy``, per run, from the
exploration schedule) and otherwise any of the A actions uniformly, so

    v(s') = p max_a' Q(s', a') + (1 - p) mean_a' Q(s', a')
    Q(s, a) <- Q(s, a) + alpha [r + discount * v(s') - Q(s, a)]

computed as max - (1 - p) (max - mean): without exploration (p = 1, ``agent.eps0`` = 0) it is the
max itself, bit for bit, and the learner is Q-learning. It learns the value of the exploring
policy (on-policy), which tends to Q-learning's as the exploration decays; the expectation
replaces SARSA's sampled next action, so the target has no variance from the next action.

- **One env per run**: one write per run; the learner returns
  :class:`~aquajax.learners.base.Written` for the incremental stopping rule.
- **Several envs per run**: an entry visited by k envs moves by alpha times the mean of their k TD
  errors (:func:`aquajax.tabular.table.scatter_mean`), as Q-learning's.
"""

from __future__ import annotations

from typing import NamedTuple

import jax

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
LABEL = "expected SARSA"  # its name on the console and in reports
SETTINGS: dict = {}  # no learner.* settings: the agent.* hyperparameters, whose eps0 and t_eps set p


class Tables(NamedTuple):
    q: Array  # (S, R, A), the tables


def make(shape: Shape) -> Learner:
    """Expected SARSA for ``shape``."""
    n_actions, n_envs = shape.n_actions, shape.n_envs

    def init(q0: Array) -> Tables:
        return Tables(q=q0)

    def start(state: Tables, s0: Array) -> Cursor:
        return greedy_cursor(state.q, s0, n_actions, n_envs)

    def update(state: Tables, cursor: Cursor, tr: Transition, agent: AgentParams, learn: Array):
        """One TD step toward r + discount * v(s'), v the epsilon-greedy expectation."""
        q, n_runs = state.q.reshape(-1), state.q.shape[1]
        rows_next = table.rows(q, tr.s_next, n_actions)
        target = qlearning.td_target(tr.r, tr.discount, expected_value(rows_next, tr.p_greedy))
        index = table.entry(tr.s, tr.a, n_actions, n_runs)
        q_sa = q.at[index].get(mode="promise_in_bounds")
        q, scratch = table.move_entries(q, cursor.scratch, index, q_sa, agent.alpha, target - q_sa, learn, n_envs)
        greedy_next, written = greedy_after(q, tr, n_actions, cursor.greedy, kernels.row_argmax(rows_next))
        return Tables(q=q.reshape(state.q.shape)), Cursor(greedy=greedy_next, scratch=scratch), written

    return Learner(init=init, start=start, act=epsilon_greedy_act(shape), update=update,
                   greedy=lambda state: table.greedy(state.q))


def expected_value(q_rows: Array, p_greedy: Array) -> Array:
    """The value of rows ``q_rows`` (..., R, A) under epsilon-greedy acting, greedy with probability
    ``p_greedy`` (R,): max - (1 - p) (max - mean), (..., R)."""
    best = kernels.row_argmax_max(q_rows)[1]
    return best - (1.0 - p_greedy) * (best - kernels.row_mean(q_rows))
