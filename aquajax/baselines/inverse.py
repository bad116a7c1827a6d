"""The one-step model inverse: each day, the control whose predicted weight is tomorrow's reference.

Every step t, from the weight w measured that day (the plant's), the nominal
model predicts the next weight under a candidate control by the environment's
own step (:func:`aquajax.sim.env.apply_controls`: its integrator, sub-steps,
``step_days`` and that day's water), and the policy applies the control whose
prediction lands on the reference's next weight w_ref(t + 1):

- ``inverse``: the action of the learner's grid (feeding levels; for tanks the
  feed x temperature product grid) of least |w_pred - w_ref(t + 1)|; ties go to
  the least feed (the first such action: actions run feed-major, so a tie in
  feed goes to the lower temperature).
- ``inverse_continuous``: the feeding level in [f_lo, f_hi] of the grid's range
  whose prediction is w_ref(t + 1), by :data:`BISECTION_STEPS` halvings of the
  range (the one-step weight rises with f); the nearest bound when none hits
  it, and the least feed where feed makes no difference (no growth: DO below
  DOmin, UIA above UIAmax). Tanks hold the farm baselines' temperature, Topt within the tank's range
  (:func:`aquajax.baselines.farm.tank_temperature`): on the default tank task
  the least of the grid's temperatures (29.6 C, Topt 29.7 C) needs the same
  feed to 0.1 g, the highest (30.7 C) 29 % more.

It looks one day ahead and prices no feed: the simplest model-based feedback,
with a model and a daily weighing. Under disturbance it predicts with the
nominal model and acts on the plant, as MPC does.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from aquajax.baselines import farm
from aquajax.evaluation import evaluate
from aquajax.evaluation.evaluate import Rollout
from aquajax.sim import env
from aquajax.tabular.discretise import Discretiser

Array = jax.Array

BISECTION_STEPS = 30  # halvings of the feeding range: 2^-30 of it, below float32's resolution of f


def _next_reference(t: Array, params: env.EnvParams) -> Array:
    """w_ref(t + 1), g (the last value past the reference's end)."""
    return params.w_ref[jnp.minimum(t + 1, params.w_ref.shape[-1] - 1)]


def grid_action(state: env.EnvState, params: env.EnvParams, config: env.EnvConfig, bias: Array | None = None) -> Array:
    """The action (int32) whose one-step prediction by ``params`` from ``state`` is nearest the
    reference's next weight; the least feed among equals. With ``bias``, the prediction's growth is
    scaled by it (``w + bias (w_next - w)``: a farm's growth bias learnt from its weighings)."""

    def predicted(action):
        w_next = env.step(None, state, action, params, config)[1].w
        return w_next if bias is None else state.w + bias * (w_next - state.w)

    w_next = jax.vmap(predicted)(jnp.arange(config.n_actions, dtype=jnp.int32))
    return jnp.argmin(jnp.abs(w_next - _next_reference(state.t, params))).astype(jnp.int32)


def state_actions(params: env.EnvParams, config: env.EnvConfig, grid: Discretiser) -> Array:
    """:func:`grid_action` of every state (S,) of a table's grid, int32: from the middle weight of
    its weight bin on the first step of its time bin (the last decision step at most). What a
    table deploys where training never went under ``evaluate.unvisited=model``
    (:mod:`aquajax.tabular.policy`)."""
    t = jnp.minimum(jnp.arange(grid.n_tbins, dtype=jnp.int32) * grid.dt, config.horizon - 1)
    w = grid.w_min + (jnp.arange(grid.n_wbins, dtype=jnp.float32) + 0.5) * grid.dw
    t, w = jnp.repeat(t, grid.n_wbins), jnp.tile(w, grid.n_tbins)  # state t_bin * n_wbins + w_bin

    def one(w, t):
        return grid_action(env.EnvState(w=w, t=t, feed=jnp.float32(0.0)), params, config)

    return jax.vmap(one)(w, t)


def continuous_level(state: env.EnvState, T: Array, params: env.EnvParams, config: env.EnvConfig) -> Array:
    """The feeding level in the grid's range whose one-step prediction by ``params`` from ``state``
    at temperature ``T`` (degC) is the reference's next weight (bisection; the nearest bound if none
    is; the lowest level if feed changes nothing)."""
    predicted = lambda f: env.apply_controls(state, f, T, params, config)[1].w  # noqa: E731
    f_lo, f_hi = params.feed_levels[0], params.feed_levels[-1]
    level = farm.bisect(predicted, _next_reference(state.t, params), f_lo, f_hi, BISECTION_STEPS)
    feed_helps = predicted(f_hi) > predicted(f_lo)  # else (no growth, e.g. DO below DOmin) every f ties
    return jnp.where(feed_helps, jnp.clip(level, f_lo, f_hi), f_lo)


def rollout(params: env.EnvParams, config: env.EnvConfig, plant: env.EnvParams | None = None) -> Rollout:
    """``inverse`` on ``plant`` (default ``params``), predicting with ``params``."""
    plant = params if plant is None else plant

    def decide(memory, state):
        f, T = env.controls(grid_action(state, params, config), state, params, config)
        return memory, f, T

    return evaluate.control_rollout(decide, None, plant, config)[0]


def continuous_rollout(params: env.EnvParams, config: env.EnvConfig, temperature: Array,
                       plant: env.EnvParams | None = None) -> Rollout:
    """``inverse_continuous`` on ``plant`` (default ``params``), predicting with ``params``;
    ``temperature``: a tank's, degC (a cage's is the water's)."""
    plant = params if plant is None else plant

    def decide(memory, state):
        T = temperature if config.system == "tank" else env.exogenous_temperature(state, params)
        return memory, continuous_level(state, T, params, config), T

    return evaluate.control_rollout(decide, None, plant, config)[0]
