"""The policy a trained table deploys: its greedy action, with a rule for what training never saw.

A table learnt along the trajectories training visited holds, in every other state, the values
it started with. Read by plain argmax, such a state (or an action never tried in a visited
state) is decided by the initial values, not by learning: with every entry initialised to 0 and
every reward negative, an untried action (value 0) beats every tried one, and a state never
visited takes action 0, the lowest ration. A cage that falls behind the trajectories seen in
training then starves further (measured in docs/robustness.md). ``evaluate.unvisited`` chooses
the rule (:data:`RULES`):

- ``"argmax"`` (default): the table's argmax in every state (the paper's greedy policy, read
  literally);
- ``"nearest"``: in a visited state, the argmax over the actions tried there; a state
  never visited takes the action of the nearest visited weight bin of its time bin (the lighter
  one where two are equally near); a time bin without a visited state keeps the argmax.
- ``"model"``: in a visited state, the argmax over the actions tried there; a state never
  visited takes the model's action there (``model_actions``: the one-step model inverse's,
  :func:`aquajax.baselines.inverse.state_actions`), so a table deployed off its training
  trajectories falls back on the model, not on its initial values.

``nearest`` does not rescue a cage that leaves the trajectories of training: on cages with a
seasonal temperature swing it cuts the tables' median MAPE from about 120 % to 40 %; ``model``
to 19 %, with 83 % of the cages within 5 % of the target, where the nominal task barely moves
(docs/robustness.md). The default stays the paper's argmax, which every documented figure uses.

An entry counts as **tried** when it differs from the table's initial value
(:func:`tried`): a TD update moves an entry unless its target equals it exactly, which the
growth model's continuous rewards make a measure-zero event. Every learner whose tables start
from :func:`aquajax.tabular.table.init` is covered by that test, with no extra state to train.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from aquajax.tabular.discretise import Discretiser

Array = jax.Array

RULES = ("argmax", "nearest", "model")


def tried(q: Array, q_initial: Array) -> Array:
    """(S, A) bool: the entries training moved away from their initial value ``q_initial`` (S, A)."""
    return q != q_initial


def deployed(q: Array, q_initial: Array, grid: Discretiser, rule: str = "argmax",
             model_actions: Array | None = None) -> Array:
    """The action (S,) int32 a table ``q`` (S, A) deploys in each state under ``rule`` (:data:`RULES`);
    ``model_actions`` (S,): the model's action in each state, for ``rule="model"``."""
    if rule not in RULES:
        raise ValueError(f"unknown evaluate.unvisited {rule!r}; allowed: {list(RULES)}")
    if rule == "argmax":
        return jnp.argmax(q, axis=-1).astype(jnp.int32)
    moved = tried(q, q_initial)
    visited = jnp.any(moved, axis=-1)
    best_tried = jnp.argmax(jnp.where(moved, q, -jnp.inf), axis=-1).astype(jnp.int32)
    if rule == "model":
        if model_actions is None:
            raise ValueError("evaluate.unvisited='model' needs the model's action in every state")
        return jnp.where(visited, best_tried, jnp.asarray(model_actions, jnp.int32))
    own = jnp.where(visited, best_tried, jnp.argmax(q, axis=-1).astype(jnp.int32))
    return nearest_visited(own, visited, grid)


def nearest_visited(action: Array, visited: Array, grid: Discretiser) -> Array:
    """``action`` (S,) with each unvisited state's replaced by that of the nearest visited weight
    bin of its time bin (the lighter on a tie); time bins without a visited state are kept."""
    n_t, n_w = grid.n_tbins, grid.n_wbins
    a, seen = action[: n_t * n_w].reshape(n_t, n_w), visited[: n_t * n_w].reshape(n_t, n_w)
    bins = jnp.arange(n_w)
    distance = jnp.abs(bins[:, None] - bins[None, :])  # (w, w'), in bins
    # the nearest visited w' of each w: argmin over w' of the distance, unvisited w' ruled out;
    # argmin takes the first (the lighter) of two equally near bins
    far = jnp.where(seen[:, None, :], distance[None], n_w + 1)  # (t, w, w')
    source = jnp.argmin(far, axis=-1)  # (t, w)
    borrowed = jnp.take_along_axis(a, source, axis=-1)
    out = jnp.where(seen | ~jnp.any(seen, axis=-1, keepdims=True), a, borrowed)
    return action.at[: n_t * n_w].set(out.reshape(-1))
