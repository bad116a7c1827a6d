"""Farm practice with weighings and no model: the feeding chart's shape, rescaled by the scale's verdict.

A farmer feeds by a chart (% of body weight per day by weight class; the farm
table's, :mod:`aquajax.baselines.farm`), weighs his fish every ``weigh_every``
decision steps (days at the default ``step_days`` = 1; step 0 included), and
knows the growth curve he wants, w_ref; he knows nothing of the growth model.
On step t, with the last weighing w_meas taken on step t_w <= t:

    w_est(t)  = w_meas * w_ref(t) / w_ref(t_w)                       his estimate, g
    factor    = clip(1 + k * (w_ref(t_w) / w_meas - 1), 0, factor_max)   set at the weighing
    ration(t) = c * rate(w_est) / 100 * w_est * factor               g per fish per day

``rate(w)`` is the chart's % of body weight per day at weight w. Between
weighings the estimate grows as the reference has since the weighing, so
the correction factor is that of the weighing: ``w_ref(t) / w_est(t)`` =
``w_ref(t_w) / w_meas``. The chart's own rations exceed the model's maximal
ration everywhere on the reference, so what the farmer keeps of it is its
shape (the rates relative to each other); ``c`` scales it, and ``k`` is the
proportional gain on the relative deficit at a weighing (k = 0: the scaled
chart alone; a factor 0 feeds the least the grid allows, ``factor_max``
caps the correction).

The fish eat the ration: the plant's feeding level is ration / (ration_max w)
at their true weight w (:func:`~aquajax.baselines.farm.ration_level`), clipped
to the feeding bounds. Tanks hold the farm baselines' temperature
(:func:`~aquajax.baselines.farm.tank_temperature`).

**The gains** (c, k) are chosen once on the nominal model (:func:`tune`): the
pair of least MAPE on a grid of ``scale_points`` values of c evenly spaced in
log over ``scale_range`` times the values of k in ``gains`` (defaults 48 in
[0.02, 1] and 0, 1, 2, 4, 8, 16, 32, 64, with ``factor_max`` = 2: on the
default cage and tank tasks c = 0.174, k = 32, MAPE 2.07 %; docs/baselines.md).

The decision (:func:`weigh`, :func:`ration`) takes only the weighings, the
step, the chart, the reference and the gains: the policy never reads the growth
model (tested); the search that picks its gains does, as a farm would set its
rule on past cycles.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp

from aquajax.baselines import farm
from aquajax.evaluation import evaluate, metrics
from aquajax.evaluation.evaluate import Rollout
from aquajax.sim import env

Array = jax.Array


class Chart(NamedTuple):
    upper_g: Array  # (C,), upper edge of each weight class, g
    percent: Array  # (C,), the class's ration, % of body weight per day


class Gains(NamedTuple):
    scale: Array  # (...), c: multiplier of the chart's rates
    gain: Array  # (...), k: proportional gain on the relative weight deficit at a weighing


class Rule(NamedTuple):
    """The rule beside its gains (static)."""

    weigh_every: int  # steps between weighings (step 0 is one)
    factor_max: float  # the correction factor's upper bound


class Weighing(NamedTuple):
    w: Array  # (), the last measured weight, g
    t: Array  # (), int32, the step it was measured on


def weigh(last: Weighing, w: Array, t: Array, every: int) -> Weighing:
    """The farmer's record on step ``t`` with fish of weight ``w`` (g): a new weighing every
    ``every`` steps, step 0 included; else ``last``."""
    due = t % every == 0
    return Weighing(w=jnp.where(due, w, last.w), t=jnp.where(due, t, last.t))


def ration(last: Weighing, t: Array, chart: Chart, w_ref: Array, gains: Gains, factor_max: float) -> Array:
    """The ration of step ``t``, g per fish per day (the module docstring's rule), from the last
    weighing and the reference ``w_ref`` (D,) g (steps past its end read its last value)."""
    ref = lambda s: w_ref[jnp.minimum(s, w_ref.shape[-1] - 1)]  # noqa: E731
    w_est = last.w * ref(t) / ref(last.t)
    factor = jnp.clip(1.0 + gains.gain * (ref(last.t) / last.w - 1.0), 0.0, factor_max)
    return gains.scale * farm.chart_rate(w_est, chart.upper_g, chart.percent) / 100.0 * w_est * factor


def rollout(params: env.EnvParams, config: env.EnvConfig, chart: Chart, gains: Gains, rule: Rule,
            temperature: Array, plant: env.EnvParams | None = None) -> Rollout:
    """Feed by the rule on ``plant`` (default ``params``), weighing its fish.

    Of ``params`` (the policy's side) the rule reads the reference ``w_ref`` only; the plant
    turns each ration into its feeding level at the fish's weight. ``temperature``: degC, tanks.
    """
    plant = params if plant is None else plant

    def decide(last, state):
        last = weigh(last, state.w, state.t, rule.weigh_every)
        grams = ration(last, state.t, chart, params.w_ref, gains, rule.factor_max)
        return last, farm.ration_level(grams, state.w, plant), temperature

    never_read = Weighing(w=jnp.ones((), jnp.float32), t=jnp.zeros((), jnp.int32))  # step 0 weighs
    return evaluate.control_rollout(decide, never_read, plant, config)[0]


def candidates(scale_range: tuple[float, float], scale_points: int, gains: tuple[float, ...]) -> Gains:
    """The search grid: every (c, k) pair, leaves (scale_points * len(gains),), c evenly spaced in
    log over ``scale_range``."""
    c, k = jnp.meshgrid(jnp.geomspace(*scale_range, scale_points), jnp.asarray(gains, jnp.float32),
                        indexing="ij")
    return Gains(scale=c.ravel().astype(jnp.float32), gain=k.ravel())


def tune(params: env.EnvParams, config: env.EnvConfig, chart: Chart, rule: Rule, temperature: Array,
         grid: Gains) -> Gains:
    """The gains of ``grid`` (leaves (N,)) whose rollout on ``params`` has the least MAPE (the first
    of equals; a NaN MAPE never wins)."""

    def score(gains):
        r = rollout(params, config, chart, gains, rule, temperature)
        return metrics.mape(r.w, r.w_ref)

    mape = jax.vmap(score)(grid)
    best = jnp.argmin(jnp.where(jnp.isnan(mape), jnp.inf, mape))
    return jax.tree_util.tree_map(lambda x: x[best], grid)
