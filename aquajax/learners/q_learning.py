"""Watkins's Q-learning (paper eq. 12, Algorithm 1), the paper presets' learner.

    Q(s, a) <- Q(s, a) + alpha [r + discount * max_a' Q(s', a') - Q(s, a)]

with epsilon-greedy exploration from one uniform draw per decision
(:func:`aquajax.learners.base.epsilon_greedy_act`). Built from :mod:`aquajax.tabular.qlearning`'s
one-transition pieces (:func:`~aquajax.tabular.qlearning.td_target`,
:func:`~aquajax.tabular.qlearning.toward`) on the batch layout of :mod:`aquajax.tabular.table`.

- **One env per run** (the paper's sequential algorithm): the state also keeps each run's
  greedy table (S, R), the greedy action of every state, exact because a step rescans the
  one row it writes, after the write. So a step reads one entry of the next state (the
  bootstrap's max is its value at its greedy action) instead of its row; the cursor is the
  greedy action of each env's current state. (Measured pinned to one core, 512 tank runs:
  7.3e6 env-steps/s against 5.5e6 with the next state's row read and reduced.)
- **Several envs per run**: all envs act on the same table; the step's update to an entry
  (s, a) visited by k envs is alpha times the mean of their k TD errors, all computed from
  the table before the step (:func:`aquajax.tabular.table.scatter_mean`, whose scratch table lives in
  the cursor). With one env this is exactly the sequential update.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp

from aquajax.learners.base import AgentParams, Learner, Shape, Transition, Written, epsilon_greedy_act
from aquajax.tabular import kernels, qlearning, table

Array = jax.Array
LABEL = "Q-learning"  # its name on the console and in reports
SETTINGS: dict = {}  # no learner.* settings: its hyperparameters are the agent.* keys


class Sequential(NamedTuple):
    q: Array  # (S, R, A), the tables
    greedy: Array  # (S, R), int32, the greedy action of every state (kept exact)


class Averaged(NamedTuple):
    q: Array  # (S, R, A), the tables


class Cursor(NamedTuple):
    greedy: Array  # (E, R), int32, the greedy action of each env's current state
    scratch: Array  # (S * R * A,) all-zero scratch of table.scatter_mean (several envs), else (0,)


def make(shape: Shape) -> Learner:
    """Q-learning for ``shape``: the sequential form for one env per run, else the averaged one."""
    return _sequential(shape) if shape.n_envs == 1 else _averaged(shape)


def _sequential(shape: Shape) -> Learner:
    n_actions, read_back = shape.n_actions, kernels.read_back(shape.n_actions)

    def init(q0: Array) -> Sequential:
        return Sequential(q=q0, greedy=table.greedy(q0))

    def start(state: Sequential, s0: Array) -> Cursor:
        return Cursor(greedy=table.gather(state.greedy.reshape(-1), s0), scratch=jnp.zeros((0,), jnp.float32))

    def update(state: Sequential, cursor: Cursor, tr: Transition, agent: AgentParams, learn: Array):
        """One write per run: set the entry, rescan its row into the greedy table."""
        q, greedy_table, n_runs = state.q.reshape(-1), state.greedy.reshape(-1), state.q.shape[1]
        greedy_next = table.gather(greedy_table, tr.s_next)
        best_next = q.at[table.entry(tr.s_next, greedy_next, n_actions, n_runs)].get(mode="promise_in_bounds")
        target = qlearning.td_target(tr.r, tr.discount, best_next)
        index = table.entry(tr.s, tr.a, n_actions, n_runs)
        q_sa = q.at[index].get(mode="promise_in_bounds")
        q = table.set_entries(q, index[0], jnp.where(learn, qlearning.toward(q_sa, target, agent.alpha), q_sa)[0])
        rescan = kernels.row_argmax(table.rows(q, tr.s[0], n_actions))
        greedy_table = table.scatter(greedy_table, tr.s[0], rescan)
        after = table.gather(greedy_table, tr.s) if read_back else rescan[None]
        new = Sequential(q=q.reshape(state.q.shape), greedy=greedy_table.reshape(state.greedy.shape))
        written = Written(s=tr.s[0], before=cursor.greedy[0], after=after[0])
        return new, cursor._replace(greedy=jnp.where(tr.s_next == tr.s, after, greedy_next)), written

    return Learner(init=init, start=start, act=epsilon_greedy_act(shape), update=update,
                   greedy=lambda state: state.greedy)


def _averaged(shape: Shape) -> Learner:
    n_actions = shape.n_actions

    def init(q0: Array) -> Averaged:
        return Averaged(q=q0)

    def start(state: Averaged, s0: Array) -> Cursor:
        q = state.q.reshape(-1)
        return Cursor(greedy=kernels.row_argmax(table.rows(q, s0, n_actions)), scratch=jnp.zeros_like(q))

    def update(state: Averaged, cursor: Cursor, tr: Transition, agent: AgentParams, learn: Array):
        """Several writes per run: add their mean TD step, then read the next states' rows again."""
        q, n_runs = state.q.reshape(-1), state.q.shape[1]
        best_next = kernels.row_argmax_max(table.rows(q, tr.s_next, n_actions))[1]
        target = qlearning.td_target(tr.r, tr.discount, best_next)
        index = table.entry(tr.s, tr.a, n_actions, n_runs)
        q_sa = q.at[index].get(mode="promise_in_bounds")
        q, scratch = table.scatter_mean(q, cursor.scratch, index, agent.alpha * (target - q_sa), learn)
        cursor = Cursor(greedy=kernels.row_argmax(table.rows(q, tr.s_next, n_actions)), scratch=scratch)
        return Averaged(q=q.reshape(state.q.shape)), cursor, None

    return Learner(init=init, start=start, act=epsilon_greedy_act(shape), update=update,
                   greedy=lambda state: table.greedy(state.q))
