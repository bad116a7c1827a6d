"""Watkins's Q(lambda) (Watkins 1989; Sutton and Barto 2018, section 12.10): Q-learning with
eligibility traces that are cut after an exploratory action.

At every step, with delta = r + discount * max_a' Q(s', a') - Q(s, a) (Q-learning's TD error):

    e(s, a) <- e(s, a) + 1   (traces=accumulating)   or   1   (traces=replacing, the default)
    Q(x, b) <- Q(x, b) + alpha * delta * e(x, b)      for every traced pair (x, b)
    e       <- discount * lambda * e

and before the step every trace is cut (set to 0) if its action was exploratory: not greedy in
the table it was chosen from, i.e. its value below its state's maximum (an explored action that
ties the maximum counts as greedy). So a trace only credits steps of the greedy policy, whose
return Q-learning's target estimates. The decay is the step's discount (0 after a terminal step)
times lambda = ``learner.trace_decay`` (``AgentParams.learner["trace_decay"]``, one value per run, in [0, 1];
a ``grid`` may vary it). Lambda 0 is one-step Q-learning, bit for bit.

**Bounded traces.** Traces over the whole table would cost a pass over it every step. Here each
env's trace is a ring buffer of its last K = ``learner.trace_length`` steps (slot k: the flat
table position of the pair visited then, and its trace). A revisited pair moves to the newest
slot (its older slot is emptied, its trace carried over when accumulating), so an env holds a
pair at most once; a pair not visited in the last K steps is dropped, with a trace of at most
(gamma lambda)^K (accumulating: that over 1 - gamma lambda). The defaults, lambda 0.8 and K = 32,
drop at most 0.8^32 = 8e-4 (gamma <= 1); a step costs a scatter of K entries per env. The buffers
are the cursor's: traces start empty every episode, and the learner's state is the table alone.

**Several envs per run**: each env keeps its own traces; an entry traced by k envs moves by alpha
times the mean of their k ``delta * e`` (:func:`aquajax.tabular.table.scatter_mean`), so lambda 0 is
Q-learning's averaged update.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp

from aquajax.learners.base import AgentParams, Learner, Setting, Shape, Transition, epsilon_greedy_act, greedy_after
from aquajax.ranges import at_least, within
from aquajax.tabular import kernels, qlearning, table

Array = jax.Array
TRACES = ("accumulating", "replacing")
LABEL = "Q(lambda)"  # its name on the console and in reports
SETTINGS = {  # learner.*: lambda, one value per run; the traces' kind and length, static
    "trace_decay": Setting(0.8, within(0, 1), per_run=True),  # 0: one-step Q-learning, bit for bit
    "traces": Setting("replacing", choices=TRACES),  # a revisit sets the trace to 1, or adds 1
    "trace_length": Setting(32, at_least(1, " (steps a trace keeps)")),  # drops at most 0.8^32 = 8e-4
}
DROPPED_WARNING = 0.01  # a trace the ring buffer drops above this ((gamma lambda)^K) is warned of


def warnings(settings: dict, gamma: float) -> list[str]:
    """Where the ring buffer drops traces above 1 %: (gamma lambda)^K at the largest ``gamma``
    and lambda (``settings``' per-run values are the largest of the run's grid)."""
    decay, length = settings["trace_decay"], settings["trace_length"]
    dropped = (gamma * decay) ** length
    if dropped <= DROPPED_WARNING:
        return []
    return [f"learner.trace_length={length} drops traces up to (gamma lambda)^K = {dropped:.2g} "
            f"(gamma {gamma:g}, lambda {decay:g}); a longer trace keeps them"]


class Tables(NamedTuple):
    q: Array  # (S, R, A), the tables


class Cursor(NamedTuple):
    greedy: Array  # (E, R), int32, the greedy action of each env's current state
    pair: Array  # (K, E, R), int32, flat table position of each slot's pair
    trace: Array  # (K, E, R), its eligibility trace (0: an empty slot)
    slot: Array  # (), int32, the slot the next visit goes to (steps so far, mod K)
    scratch: Array  # (S * R * A,) all-zero scratch of table.scatter_mean (several envs), else (0,)


def make(shape: Shape, traces: str, trace_length: int) -> Learner:
    """Q(lambda) for ``shape`` with ``traces`` (:data:`TRACES`) of the last ``trace_length`` steps."""
    if traces not in TRACES:
        raise ValueError(f"learner.traces={traces!r} is unknown; allowed: {list(TRACES)}")
    if not (isinstance(trace_length, int) and trace_length >= 1):
        raise ValueError(f"learner.trace_length={trace_length!r} is out of range; allowed: a whole number >= 1")
    n_actions, n_envs, length = shape.n_actions, shape.n_envs, trace_length

    def init(q0: Array) -> Tables:
        return Tables(q=q0)

    def start(state: Tables, s0: Array) -> Cursor:
        q = state.q.reshape(-1)
        return Cursor(greedy=kernels.row_argmax(table.rows(q, s0, n_actions)),
                      pair=jnp.zeros((length,) + s0.shape, jnp.int32), trace=jnp.zeros((length,) + s0.shape),
                      slot=jnp.zeros((), jnp.int32), scratch=jnp.zeros(q.shape if n_envs > 1 else (0,)))

    def update(state: Tables, cursor: Cursor, tr: Transition, agent: AgentParams, learn: Array):
        """Visit (s, a), move every traced entry by alpha * delta * e, decay the traces."""
        q, n_runs = state.q.reshape(-1), state.q.shape[1]
        best_next = kernels.row_argmax_max(table.rows(q, tr.s_next, n_actions))[1]
        index = table.entry(tr.s, tr.a, n_actions, n_runs)
        q_sa = q.at[index].get(mode="promise_in_bounds")
        q_max = q.at[table.entry(tr.s, cursor.greedy, n_actions, n_runs)].get(mode="promise_in_bounds")
        delta = qlearning.td_target(tr.r, tr.discount, best_next) - q_sa
        pair, trace = visit(cursor, index, q_sa >= q_max, traces == "accumulating")
        q_old = q.at[pair].get(mode="promise_in_bounds")
        q, scratch = table.move_entries(q, cursor.scratch, pair, q_old, agent.alpha, delta * trace,
                                        learn & (trace > 0), n_envs)
        greedy_next, _ = greedy_after(q, tr, n_actions)
        cursor = Cursor(greedy=greedy_next, pair=pair, trace=trace * (tr.discount * agent.learner["trace_decay"]),
                        slot=(cursor.slot + 1) % length, scratch=scratch)
        return Tables(q=q.reshape(state.q.shape)), cursor, None

    return Learner(init=init, start=start, act=epsilon_greedy_act(shape), update=update,
                   greedy=lambda state: table.greedy(state.q), writes_once=False)


def visit(cursor: Cursor, index: Array, greedy: Array, accumulating: bool) -> tuple[Array, Array]:
    """The ring buffers after each env visits the pair at flat position ``index`` (E, R).

    Every trace is cut where the action was not ``greedy`` (E, R); the pair's older slot, if it
    has one, is emptied, and the pair takes slot ``cursor.slot`` (the oldest visit's) with trace 1,
    plus its old trace when ``accumulating``. Returns (pair, trace), each (K, E, R).
    """
    trace = jnp.where(greedy, cursor.trace, 0.0)
    same = cursor.pair == index
    held = jnp.sum(jnp.where(same, trace, 0.0), axis=0)  # at most one slot holds the pair
    trace = jnp.where(same, 0.0, trace)
    new = 1.0 + held if accumulating else jnp.ones_like(held)
    return cursor.pair.at[cursor.slot].set(index), trace.at[cursor.slot].set(new)
