"""Greedy evaluation of trained Q-tables: a rollout over the culture period, and its metrics.

The rollout starts at the stocking weight and follows the table's greedy action
in every state for the ``horizon`` steps of the culture period (whatever the
training's episode end), so every run is judged on the same days. With
``harvest_at_last_bins`` the fish is harvested once it reaches the last time
and weight bin (the authors' terminal rule): from then on its weight is held
and no feed is given.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp

from aquajax.evaluation import metrics
from aquajax.sim import env
from aquajax.tabular import discretise
from aquajax.tabular.discretise import Discretiser

Array = jax.Array


class Rollout(NamedTuple):
    w: Array  # (D,), weight on each day, g (w[0] the stocking weight)
    w_ref: Array  # (D,), reference weight on each day, g
    f: Array  # (D - 1,), feeding level applied on each step
    T: Array  # (D - 1,), temperature on each step, degC
    ration: Array  # (D - 1,), feed given on each step, g per fish
    action: Array  # (D - 1,), int32, action index (-1 for controls off the action grid)
    reward: Array  # (D - 1,), reward of each step (the training reward, undiscounted)


def greedy_rollout(
    q: Array, params: env.EnvParams, config: env.EnvConfig, grid: Discretiser, harvest_at_last_bins: bool = False
) -> Rollout:
    """Follow the greedy policy of ``q`` ((S * A,) or (S, A)) for ``config.horizon`` steps.

    ``grid`` is a :class:`~aquajax.tabular.discretise.Discretiser`, or one run's
    :class:`~aquajax.tabular.discretise.GridParams` (the trainer maps this over its runs for
    ``stop_on="plan"``).
    """
    table = q.reshape(-1, config.n_actions)
    return _table_rollout(lambda s: jnp.argmax(table[s]).astype(jnp.int32), params, config, grid,
                          harvest_at_last_bins)


def policy_rollout(
    policy: Array, params: env.EnvParams, config: env.EnvConfig, grid: Discretiser, harvest_at_last_bins: bool = False
) -> Rollout:
    """Follow a table policy ``policy`` (S,) (an action index per state) for ``config.horizon`` steps:
    :func:`greedy_rollout` of any table whose greedy actions are ``policy``."""
    return _table_rollout(lambda s: policy[s].astype(jnp.int32), params, config, grid, harvest_at_last_bins)


def _table_rollout(act, params, config, grid, harvest_at_last_bins) -> Rollout:
    """Rollout of the action ``act(s)`` in each day's state s."""

    def body(state: env.EnvState, _):
        s = discretise.state_index(state.w, state.t, grid)
        action = act(s)
        _, nxt, r, _, info = env.step(None, state, action, params, config)
        if harvest_at_last_bins:
            harvested = env.harvested(state.w, state.t, discretise.harvest(grid))
            nxt = nxt._replace(w=jnp.where(harvested, state.w, nxt.w))
            info = info._replace(f=jnp.where(harvested, 0.0, info.f), ration=jnp.where(harvested, 0.0, info.ration))
            r = jnp.where(harvested, 0.0, r)
        return nxt, (nxt.w, info.f, info.T, info.ration, action, r)

    _, start = env.reset(None, params)
    _, (w, f, T, ration, action, r) = jax.lax.scan(body, start, None, length=config.horizon)
    return _assemble(start, params, config, w, f, T, ration, action, r)


def _assemble(start, params, config, w, f, T, ration, action, r) -> Rollout:
    w = jnp.concatenate([start.w[None], w])
    steps = jnp.arange(config.horizon + 1)
    w_ref = params.w_ref[jnp.minimum(steps, params.w_ref.shape[-1] - 1)]
    return Rollout(w=w, w_ref=w_ref, f=f, T=T, ration=ration, action=action, reward=r)


def control_rollout(decide, carry, params: env.EnvParams, config: env.EnvConfig) -> tuple[Rollout, object]:
    """Roll out a policy that sets continuous controls, for ``config.horizon`` steps.

    Args:
      decide: ``decide(carry, state) -> (carry, f, T)``, the feeding level and
        temperature (degC) to apply in ``state`` (an :class:`env.EnvState`);
        ``carry`` is the policy's own memory (e.g. a plan), or None.
      carry: the policy's initial memory.
      params, config: the environment the policy acts on.

    Returns:
      The rollout and the policy's final memory.
    """

    def body(loop, _):
        memory, state = loop
        memory, f, T = decide(memory, state)
        if config.system == "cage":  # the water, not the policy, sets a cage's temperature
            T = env.exogenous_temperature(state, params)
        _, nxt, r, _, info = env.apply_controls(state, f, T, params, config)
        return (memory, nxt), (nxt.w, info.f, info.T, info.ration, r)

    _, start = env.reset(None, params)
    (memory, _), (w, f, T, ration, r) = jax.lax.scan(body, (carry, start), None, length=config.horizon)
    action = jnp.full(f.shape, -1, jnp.int32)
    return _assemble(start, params, config, w, f, T, ration, action, r), memory


def evaluate(
    q: Array, params: env.EnvParams, config: env.EnvConfig, grid: Discretiser, harvest_at_last_bins: bool = False
):
    """Greedy rollout of one table and its :func:`metrics.summary`."""
    rollout = greedy_rollout(q, params, config, grid, harvest_at_last_bins)
    return rollout, metrics.summary(rollout.w, rollout.w_ref, rollout.ration)
