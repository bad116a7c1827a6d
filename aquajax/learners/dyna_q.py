"""Dyna-Q (Sutton 1990; Sutton and Barto 2018, section 8.2): Q-learning plus planning updates
from a table model of the transitions seen.

Every env step is a Q-learning update of the pair (s, a) just visited, then the model remembers
that pair's last outcome (reward, next state and discount), then n = ``learner.planning_steps``
planning updates follow, each a Q-learning update of a pair drawn uniformly from the pairs seen so
far, with the model's outcome in place of the environment's:

    Q(x, b) <- Q(x, b) + alpha [R(x, b) + D(x, b) max_b' Q(S'(x, b), b') - Q(x, b)]

The model is deterministic (the last outcome seen per pair), as Dyna-Q's; a (weight bin, time bin)
state's outcome varies with the weight inside the bin, so it is the latest sample. The pairs seen
are listed in the order of their first visit (capacity S x A, never full): a planning update draws
an index uniformly below their count from one uniform of the learner's own (``Learner.draws`` = n
per env step, from a key the exploration never uses), so exploration is Q-learning's. With
n = 0 the learner is Q-learning, bit for bit. Model and list are part of the learner's state
(checkpointed; they persist across episodes). Costs: four more arrays of the table's size, and
n + 1 updates per env step.

- **One env per run**: the n planning updates of a step run one after another, each on the table
  the previous one left.
- **Several envs per run**: the real updates of a step's envs are averaged per entry, as
  Q-learning's; the model keeps the outcome of the last env (by index) that visited a pair; each
  of the n planning rounds draws one pair per env and averages their updates per entry in turn.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp

from aquajax.learners.base import (
    AgentParams,
    Learner,
    Setting,
    Shape,
    Transition,
    epsilon_greedy_act,
    greedy_after,
    greedy_cursor,
)
from aquajax.learners.base import GreedyCursor as Cursor
from aquajax.ranges import at_least
from aquajax.tabular import kernels, qlearning, table

Array = jax.Array
LABEL = "Dyna-Q"  # its name on the console and in reports
SETTINGS = {"planning_steps": Setting(5, at_least(0, " (planning updates per env step)"))}  # static; 0: Q-learning


class Model(NamedTuple):
    q: Array  # (S, R, A), the tables
    reward: Array  # (S, R, A), the last reward seen after each pair
    next: Array  # (S, R, A), int32, the last next state seen after it; -1: never visited
    discount: Array  # (S, R, A), the last discount seen (0: it terminated the episode)
    pairs: Array  # (S * A, R), int32, the pairs seen (s * A + a, within the run), in order of first visit
    seen: Array  # (1, R), int32, how many pairs each run has seen


def make(shape: Shape, planning_steps: int) -> Learner:
    """Dyna-Q for ``shape`` with ``planning_steps`` planning updates per env step."""
    n_actions, n_envs = shape.n_actions, shape.n_envs

    def init(q: Array) -> Model:
        n_runs = q.shape[1]
        return Model(q=q, reward=jnp.zeros_like(q), next=jnp.full(q.shape, -1, jnp.int32), discount=jnp.zeros_like(q),
                     pairs=jnp.zeros((shape.n_states * n_actions, n_runs), jnp.int32),
                     seen=jnp.zeros((1, n_runs), jnp.int32))

    def start(state: Model, s0: Array) -> Cursor:
        return greedy_cursor(state.q, s0, n_actions, n_envs)

    def update(state: Model, cursor: Cursor, tr: Transition, agent: AgentParams, learn: Array):
        """The real Q-learning update, the model's memory of it, then the planning updates."""
        q, n_runs = state.q.reshape(-1), state.q.shape[1]
        index = table.entry(tr.s, tr.a, n_actions, n_runs)
        q_sa, error = td_error(q, index, tr.r, tr.discount, tr.s_next, n_actions)
        q, scratch = table.move_entries(q, cursor.scratch, index, q_sa, agent.alpha, error, learn, n_envs)
        model = remember(state, tr, index, learn)
        if planning_steps:
            q, scratch = plan(q, scratch, model, tr.u, agent.alpha, learn)
        greedy_next, _ = greedy_after(q, tr, n_actions)
        return model._replace(q=q.reshape(state.q.shape)), Cursor(greedy=greedy_next, scratch=scratch), None

    return Learner(init=init, start=start, act=epsilon_greedy_act(shape), update=update,
                   greedy=lambda state: table.greedy(state.q), draws=planning_steps, writes_once=False)


def td_error(q: Array, index: Array, r: Array, discount: Array, s_next: Array, n_actions: int) -> tuple[Array, Array]:
    """The values of the entries at flat positions ``index`` (E, R) of the flat tables ``q`` and their
    Q-learning TD errors r + discount * max_a' Q(s_next, a') - Q, each (E, R)."""
    best_next = kernels.row_argmax_max(table.rows(q, s_next, n_actions))[1]
    q_old = q.at[index].get(mode="promise_in_bounds")
    return q_old, qlearning.td_target(r, discount, best_next) - q_old


def later_repeat(index: Array, mask: Array) -> Array:
    """Whether a later env (by index) of the same run, where ``mask``, is on the same entry: (E, R)
    bool from ``index``, ``mask`` (E, R); a pairwise comparison of the E envs."""
    n_envs = index.shape[0]
    later = jnp.arange(n_envs)[None, :] > jnp.arange(n_envs)[:, None]  # (E, E'): e' after e
    same = (index[:, None] == index[None, :]) & mask[None, :]  # (E, E', R)
    return jnp.any(same & later[..., None], axis=1)


def remember(state: Model, tr: Transition, index: Array, learn: Array) -> Model:
    """The model with each learning env's outcome at its pair (``index`` (E, R), flat), the last env
    of a run on one pair winning, and the pairs seen for the first time appended to the list (as
    ``s * A + a``: a run's list holds no position of the batch, so runs may be split and joined)."""
    n_runs, n_actions, size = state.q.shape[1], state.q.shape[2], state.q.size
    write = learn if index.shape[0] == 1 else learn & ~later_repeat(index, learn)
    known = state.next.reshape(-1).at[index].get(mode="promise_in_bounds")  # -1: never visited
    fresh = write & (known < 0)
    # Out of bounds: dropped. The never-true known < -1 makes the model's writes depend on the read,
    # so XLA writes the model in place instead of copying it every step (as table.scatter_mean).
    at = jnp.where(write | (known < -1), index, size)

    def store(x: Array, value: Array) -> Array:
        return x.reshape(-1).at[at].set(value, mode="drop").reshape(x.shape)

    fresh_count = fresh.astype(jnp.int32)
    slot = state.seen + jnp.cumsum(fresh_count, axis=0) - fresh_count  # (E, R): this env's place in the list
    place = jnp.where(fresh, slot * n_runs + jnp.arange(n_runs), state.pairs.size)  # out of bounds: dropped
    pairs = state.pairs.reshape(-1).at[place].set(tr.s * n_actions + tr.a, mode="drop").reshape(state.pairs.shape)
    return state._replace(reward=store(state.reward, tr.r), next=store(state.next, tr.s_next),
                          discount=store(state.discount, tr.discount), pairs=pairs,
                          seen=state.seen + jnp.sum(fresh_count, axis=0, keepdims=True))


def plan(q: Array, scratch: Array, model: Model, u: Array, alpha: Array, learn: Array) -> tuple[Array, Array]:
    """The planning updates of the learning envs (``learn`` (E, R)) on the flat tables ``q``: one
    round per draw of ``u`` (E, R, n), each drawing one seen pair per env from its draw."""
    n_envs, n_runs, n_actions = learn.shape[0], model.q.shape[1], model.q.shape[2]
    seen, runs = model.seen[0], jnp.arange(n_runs)
    pairs, reward, next_state, discount = (x.reshape(-1) for x in (model.pairs, model.reward, model.next,
                                                                   model.discount))

    def one(carry, draw):
        q, scratch = carry
        j = jnp.clip(jnp.floor(draw * seen).astype(jnp.int32), 0, jnp.maximum(seen - 1, 0))  # uniform below seen
        seen_pair = pairs.at[j * n_runs + runs].get(mode="promise_in_bounds")  # (E, R), s * A + a
        pair = table.entry(seen_pair // n_actions, seen_pair % n_actions, n_actions, n_runs)  # flat positions
        s_next = jnp.maximum(next_state.at[pair].get(mode="promise_in_bounds"), 0)  # masked where none seen
        q_old, error = td_error(q, pair, reward.at[pair].get(mode="promise_in_bounds"),
                                discount.at[pair].get(mode="promise_in_bounds"), s_next, n_actions)
        return table.move_entries(q, scratch, pair, q_old, alpha, error, learn, n_envs), None

    return jax.lax.scan(one, (q, scratch), jnp.moveaxis(u, -1, 0))[0]
