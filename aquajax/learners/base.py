"""The interface every tabular learner implements for the batched trainer.

A learner is data plus pure functions, like an optax ``GradientTransformation``: a
:class:`Learner` of ``init``, ``start``, ``act``, ``update`` and ``greedy``, built for one
:class:`Shape`. The trainer (:mod:`aquajax.train`) steps the environments and calls them; it
never reads a table itself. Every array is batched over a **batch of R runs**, each with its
own table, and E envs per run (leading axes (E, R)); hyperparameters are :class:`AgentParams`
with leaves (R,).

    learner = learners.make("q_learning", Shape(n_states=S, n_actions=A, n_envs=E))
    state = learner.init(agent, max_feed)                    # tables, leaves (S, R, ...)
    cursor = learner.start(state, s0)                        # s0 (E, R): each env's first state
    a = learner.act(state, cursor, u, p_greedy)              # (E, R) actions from draws u (E, R)
    state, cursor, written = learner.update(state, cursor, transition, agent, learn)
    policy = learner.greedy(state)                           # (S, R) greedy action of every state

Conventions the trainer and the runner rely on:

- every leaf of a learner's state has the run axis second (per-state arrays (S, R, ...));
  its field ``q`` (S, R, A) holds the values the greedy policy reads (:mod:`aquajax.table`
  layout);
- a ``cursor`` is what the learner keeps about the envs' current states within an episode
  (e.g. their greedy actions); it is not checkpointed;
- ``update`` learns from the transitions where ``learn`` (E, R) is True and leaves the rest
  of the table as it was; with one env per run it returns :class:`Written` (the state written
  and its greedy action before and after), else None, for the trainer's stopping rule.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, NamedTuple

import jax
import numpy as np

Array = jax.Array


class Shape(NamedTuple):
    """What fixes a learner's array shapes (hashable; static under jit)."""

    n_states: int  # table rows S per run
    n_actions: int  # actions A
    n_envs: int = 1  # envs E feeding one run's table (1: the paper's sequential algorithm)


class AgentParams(NamedTuple):
    """Numeric learning hyperparameters (pytree leaves; one value per run)."""

    alpha: Array  # learning rate
    gamma: Array  # discount factor
    eps0: Array  # initial exploration probability
    t_eps: Array  # exploration decay, episodes
    q_init: Array  # initial value of every table entry
    q_init_max_feed: Array  # added to the initial value of the largest-feeding actions
    stop_patience: Array  # unchanged-policy episodes that stop a run (whole number; 0 disables)


class Transition(NamedTuple):
    """One step of every env, each (E, R)."""

    s: Array  # int32, state acted in
    a: Array  # int32, action taken
    r: Array  # reward received
    discount: Array  # gamma, or 0 where the step terminated the episode
    s_next: Array  # int32, state reached


class Written(NamedTuple):
    """The state each run wrote to at a step (one env per run), each (R,)."""

    s: Array  # int32, state written
    before: Array  # int32, its greedy action before the write
    after: Array  # int32, its greedy action after the write


class Learner(NamedTuple):
    """A tabular learner: pure functions over a batch of runs (see the module docstring)."""

    init: Callable[[AgentParams, Array], Any]  # (agent (R,), max_feed (A,) bool) -> state
    start: Callable[[Any, Array], Any]  # (state, s0 (E, R)) -> cursor
    act: Callable[[Any, Any, Array, Array], Array]  # (state, cursor, u (E, R), p_greedy (R,)) -> a (E, R)
    update: Callable[..., tuple[Any, Any, Written | None]]  # (state, cursor, Transition, agent, learn)
    greedy: Callable[[Any], Array]  # state -> (S, R) int32


ALLOWED = {"alpha": "(0, 1]", "gamma": "[0, 1]", "eps0": "[0, 1]", "t_eps": "> 0",
           "q_init": "finite", "q_init_max_feed": "finite", "stop_patience": "a whole number >= 0"}
_OK = {
    "alpha": lambda x: 0 < x <= 1,
    "gamma": lambda x: 0 <= x <= 1,
    "eps0": lambda x: 0 <= x <= 1,
    "t_eps": lambda x: x > 0,
    "q_init": np.isfinite,
    "q_init_max_feed": np.isfinite,
    "stop_patience": lambda x: x >= 0 and float(x).is_integer(),
}


def check_params(agent: AgentParams) -> None:
    """Raise ValueError (one line, naming the value) on out-of-range hyperparameters."""
    for name, ok in _OK.items():
        for value in np.atleast_1d(np.asarray(getattr(agent, name), float)):
            if not (np.isfinite(value) and ok(value)):
                raise ValueError(f"agent.{name}={value} is out of range; allowed: {ALLOWED[name]}")
