"""The interface every tabular learner implements for the batched trainer.

A learner is data plus pure functions, like an optax ``GradientTransformation``: a
:class:`Learner` of ``init``, ``start``, ``act``, ``update`` and ``greedy``, built for one
:class:`Shape`. The trainer (:mod:`aquajax.training.train`) steps the environments and calls them; it
never reads a table itself. Every array is batched over a **batch of R runs**, each with its
own table, and E envs per run (leading axes (E, R)); hyperparameters are :class:`AgentParams`
with leaves (R,).

    learner = learners.make("q_learning", Shape(n_states=S, n_actions=A, n_envs=E))
    state = learner.init(q0)                                 # q0 (S, R, A) initial tables -> leaves (S, R, ...)
    cursor = learner.start(state, s0)                        # s0 (E, R): each env's first state
    a = learner.act(state, cursor, u, p_greedy)              # (E, R) actions from draws u (E, R)
    state, cursor, written = learner.update(state, cursor, transition, agent, learn)
    policy = learner.greedy(state)                           # (S, R) greedy action of every state

Conventions the trainer and the runner rely on:

- every leaf of a learner's state has the run axis second (per-state arrays (S, R, ...));
  its field ``q`` (S, R, A) holds the values the greedy policy reads (:mod:`aquajax.tabular.table`
  layout); a run's entries hold nothing that depends on its place in the batch (no flat
  position of the batch's table: the runner splits, pads and joins runs between chunks);
- a ``cursor`` is what the learner keeps about the envs' current states within an episode
  (e.g. their greedy actions); it is not checkpointed;
- ``update`` learns from the transitions where ``learn`` (E, R) is True and leaves the rest
  of the table as it was; with one env per run it returns :class:`Written` (the state written
  and its greedy action before and after), else None, for the trainer's stopping rule.

What a learner declares besides its functions (static fields of :class:`Learner`, with
defaults that are Q-learning's, so a learner that needs neither sets neither):

- ``draws``: uniform draws of its own per env step (double Q-learning's coin, Dyna-Q's
  planned pairs). The trainer draws them only when ``draws`` > 0, from a fold of each run's key
  that the exploration draws never use (:func:`aquajax.training.train.learner_draws`), so a learner with
  draws leaves the exploration of every run as Q-learning's; they reach ``update`` as
  ``Transition.u`` (E, R, draws), else None.
- ``writes_once``: with one env per run, ``update`` changes one table row per run and returns
  :class:`Written`. A learner that writes several rows a step (eligibility traces, planning)
  sets False and returns None: the trainer then compares the whole greedy table after every
  episode (:func:`aquajax.training.train.stop_memory`), which counts the same changes.

``Transition.p_greedy`` (R,) is the probability that this episode's epsilon-greedy policy acts
greedily (expected SARSA's expectation).

A learner's own settings (the ``learner.<name>`` keys) are its module's ``SETTINGS``, a dict of
:class:`Setting`: the only place their defaults and ranges are written; the schema, the checks
and the console read them from there. They reach the learner two ways: static ones (buffer
sizes, planning steps) as keyword arguments of its module's ``make(shape, **options)``
(``TrainStatic.learner_options``), per-run numbers (``Setting.per_run``) as the leaves of
``AgentParams.learner`` (a ``grid`` may vary them).
The pieces several learners share (epsilon-greedy acting on the cursor's greedy actions, the
greedy actions after a step's writes) are at the end of this module.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from aquajax.ranges import Rule, above, at_least, within
from aquajax.tabular import kernels, qlearning, table

Array = jax.Array


class Shape(NamedTuple):
    """What fixes a learner's array shapes (hashable; static under jit)."""

    n_states: int  # table rows S per run
    n_actions: int  # actions A
    n_envs: int = 1  # envs E feeding one run's table (1: the paper's sequential algorithm)


class Setting(NamedTuple):
    """One ``learner.<name>`` setting of a learner, as its module's ``SETTINGS`` declares it."""

    default: Any  # its value unless set (bool, int, float or str: also its type)
    rule: Rule | None = None  # the range of a number (:mod:`aquajax.ranges`)
    choices: tuple[str, ...] | None = None  # the names a string may take
    per_run: bool = False  # a number per run (a leaf of AgentParams.learner; a grid may vary it), else static


class AgentParams(NamedTuple):
    """Numeric learning hyperparameters (pytree leaves; one value per run)."""

    alpha: Array  # learning rate
    gamma: Array  # discount factor
    eps0: Array  # initial exploration probability
    t_eps: Array  # exploration decay, episodes
    q_init: Array  # initial value of every table entry
    q_init_max_feed: Array  # added to the initial value of the largest-feeding actions
    stop_patience: Array  # unchanged-policy episodes that stop a run (whole number; 0 disables)
    learner: dict = {}  # the learner's per-run settings by name (Setting.per_run), e.g. q_lambda's trace_decay


class Transition(NamedTuple):
    """One step of every env, each (E, R) unless said."""

    s: Array  # int32, state acted in
    a: Array  # int32, action taken
    r: Array  # reward received
    discount: Array  # gamma, or 0 where the step terminated the episode
    s_next: Array  # int32, state reached
    u: Array | None = None  # (E, R, Learner.draws) the learner's own uniform draws in [0, 1), or None
    p_greedy: Array | None = None  # (R,) probability that this episode's policy acts greedily


class Written(NamedTuple):
    """The state each run wrote to at a step (one env per run), each (R,)."""

    s: Array  # int32, state written
    before: Array  # int32, its greedy action before the write
    after: Array  # int32, its greedy action after the write


class Learner(NamedTuple):
    """A tabular learner: pure functions over a batch of runs (see the module docstring)."""

    init: Callable[[Array], Any]  # initial tables q0 (S, R, A) (aquajax.training.train.initial_tables) -> state
    start: Callable[[Any, Array], Any]  # (state, s0 (E, R)) -> cursor
    act: Callable[[Any, Any, Array, Array], Array]  # (state, cursor, u (E, R), p_greedy (R,)) -> a (E, R)
    update: Callable[..., tuple[Any, Any, Written | None]]  # (state, cursor, Transition, agent, learn)
    greedy: Callable[[Any], Array]  # state -> (S, R) int32
    draws: int = 0  # uniform draws of its own per env step (Transition.u)
    writes_once: bool = True  # one env per run: update writes one row per run and returns Written


# The agent.* hyperparameters' ranges: the schema's (aquajax.config.schema.AgentConfig) and
# check_params', written once. stop_patience is a whole number (train.stop_patience).
AGENT_RULES = {
    "alpha": within(0, 1, "(]"),
    "gamma": within(0, 1),
    "eps0": within(0, 1),
    "t_eps": above(0, " episodes"),
    "q_init": Rule(np.isfinite, "finite"),
    "q_init_max_feed": Rule(np.isfinite, "finite"),
    "stop_patience": at_least(0, " (0 = never stop)"),
}


def check_params(agent: AgentParams, settings: dict[str, Setting] | None = None) -> None:
    """Raise ValueError (one line, naming the key and the value) on out-of-range hyperparameters
    (:data:`AGENT_RULES`); ``settings``: the learner's declaration, whose rules its per-run leaves keep."""
    checks = [(f"agent.{name}", getattr(agent, name), rule) for name, rule in AGENT_RULES.items()]
    for name, value in agent.learner.items():
        rule = (settings or {}).get(name, Setting(0.0)).rule
        if rule is not None:
            checks.append((f"learner.{name}", value, rule))
    for key, values, rule in checks:
        for value in np.atleast_1d(np.asarray(values, float)):
            whole = key == "agent.stop_patience"
            if not (np.isfinite(value) and rule.ok(value)) or (whole and not value.is_integer()):
                raise ValueError(f"{key}={value} is out of range; allowed: {'a whole number ' if whole else ''}"
                                 f"{rule.allowed}")


# ----------------------------------------------------------------------------- shared pieces


class GreedyCursor(NamedTuple):
    """The cursor of a learner that keeps no more than the envs' greedy actions."""

    greedy: Array  # (E, R), int32, the greedy action of each env's current state
    scratch: Array  # (S * R * A,) all-zero scratch of table.scatter_mean (several envs), else (0,)


def greedy_cursor(q: Array, s0: Array, n_actions: int, n_envs: int) -> GreedyCursor:
    """The :class:`GreedyCursor` at the envs' first states ``s0`` (E, R) of tables ``q`` (S, R, A)."""
    flat = q.reshape(-1)
    return GreedyCursor(greedy=kernels.row_argmax(table.rows(flat, s0, n_actions)),
                        scratch=jnp.zeros(flat.shape if n_envs > 1 else (0,)))


def epsilon_greedy_act(shape: Shape) -> Callable[[Any, Any, Array, Array], Array]:
    """``act`` for a learner whose cursor keeps ``greedy`` (E, R), the greedy action of each env's
    current state: explore with probability 1 - ``p_greedy`` (R,) from the draws ``u`` (E, R)
    (:func:`aquajax.tabular.qlearning.explore_or`), else act greedily; (E, R) int32."""
    once = kernels.once_per_step(shape.n_envs)

    def act(state, cursor, u: Array, p_greedy: Array) -> Array:
        return once(qlearning.explore_or(cursor.greedy, u, p_greedy, shape.n_actions))

    return act


def greedy_after(q_flat: Array, tr: Transition, n_actions: int, before: Array | None = None,
                 next_before: Array | None = None) -> tuple[Array, Written | None]:
    """The greedy actions after a step's writes to the flat tables ``q_flat`` (S * R * A,).

    Returns the greedy action of each env's next state (E, R) and, for a learner that wrote one
    row per run (``tr.s``) and passes ``before`` (E, R) (the cursor's greedy actions of the states
    acted in), with one env per run, the :class:`Written` of the stopping rule; else None. Such a
    learner may pass ``next_before`` (E, R), the next states' greedy actions before the write: with
    one env per run only the row written changed, so a next state's row is not read again.
    """
    if before is None or tr.s.shape[0] > 1:
        return kernels.row_argmax(table.rows(q_flat, tr.s_next, n_actions)), None
    after = kernels.row_argmax(table.rows(q_flat, tr.s[0], n_actions))
    if next_before is None:
        greedy_next = kernels.row_argmax(table.rows(q_flat, tr.s_next, n_actions))
    else:
        greedy_next = jnp.where(tr.s_next == tr.s, after, next_before)
    return greedy_next, Written(s=tr.s[0], before=before[0], after=after)
