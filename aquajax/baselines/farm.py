"""Farm practice: a printed feeding table, and the constant ration that reaches the target.

**Feeding table.** Farms feed a percentage of body weight per day that falls
with the weight class of the fish. The default table is a commercial feed
manufacturer's chart for Nile tilapia (Guabi, Brazil; reproduced in "Feeding
chart for tilapia", tilapiafarmingbrazil.blogspot.com, April 2015), which gives
the daily amount per 1000 fish by weight class; the rates below are those
amounts divided by each class's mid weight (e.g. 5-7 g: 600 g per 1000 fish,
0.6 g / 6 g = 10 % per day). A rate maps to the model's feeding level as

    f = rate / (100 * ration_max),   ration_max = 3 % of body weight per day,

clipped into the feeding grid's range [f_lo, f_hi]: the chart's rations exceed
the model's maximal ration for every class up to 475 g, so under this model the
chart feeds at f_hi throughout the reference's weights. The class is that of
the weight measured each day.

**Constant ration.** The single feeding level in [f_lo, f_hi] whose rollout ends
at the reference's final weight (bisection; the nearest bound if none does).

Tanks hold a constant temperature: the growth optimum Topt, clipped into the
tank's temperature range (or ``temperature`` when given).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from aquajax.evaluation import evaluate
from aquajax.evaluation.evaluate import Rollout
from aquajax.sim import env, growth

Array = jax.Array

# Upper edge of each weight class (g) and the chart's ration (% of body weight per day).
CHART_UPPER_G = (2.0, 3.5, 5.0, 7.0, 12.0, 20.0, 30.0, 50.0, 75.0, 100.0, 115.0, 140.0, 170.0, 200.0,
                 240.0, 280.0, 325.0, 370.0, 420.0, 475.0, 535.0, 595.0)
CHART_PERCENT = (18.0, 16.0, 16.0, 10.0, 8.0, 6.9, 6.0, 5.0, 5.0, 5.0, 4.5, 4.5, 4.0, 4.0,
                 4.0, 3.5, 3.5, 3.5, 3.0, 3.0, 2.5, 2.0)


def check_table(upper_g, percent) -> tuple[np.ndarray, np.ndarray]:
    """Validated (upper edges, rates) as float32 arrays; one-line ValueError otherwise."""
    upper, rate = np.asarray(upper_g, np.float32), np.asarray(percent, np.float32)
    if upper.ndim != 1 or upper.shape != rate.shape or len(upper) < 1:
        raise ValueError(
            f"farm feeding table needs as many class edges as rates (got {upper.shape} and {rate.shape})"
        )
    if np.any(~np.isfinite(upper)) or np.any(np.diff(upper) <= 0) or upper[0] <= 0:
        raise ValueError(f"farm feeding table class edges {upper.tolist()} must be positive and increasing")
    if np.any(~np.isfinite(rate)) or np.any(rate <= 0):
        raise ValueError(f"farm feeding table rates {rate.tolist()} must be positive % of body weight per day")
    return upper, rate


def tank_temperature(params: env.EnvParams, temperature: float | None = None) -> Array:
    """The constant temperature of the farm baselines: ``temperature`` or the model's optimum, within
    the tank's range."""
    target = growth.optimal_temperature(params.growth) if temperature is None else temperature
    return jnp.clip(target, params.temperatures[0], params.temperatures[-1])


def chart_rate(w: Array, upper_g: Array, percent: Array) -> Array:
    """The table's ration at weight ``w`` (g), % of body weight per day; classes beyond the last use its rate."""
    return percent[jnp.minimum(jnp.searchsorted(upper_g, w), upper_g.shape[0] - 1)]


def table_level(w: Array, upper_g: Array, percent: Array, params: env.EnvParams) -> Array:
    """Feeding level the table prescribes at weight ``w`` (g)."""
    f = chart_rate(w, upper_g, percent) / (100.0 * growth.max_ration(w, params.growth))
    return jnp.clip(f, params.feed_levels[0], params.feed_levels[-1])


def ration_level(ration: Array, w: Array, params: env.EnvParams) -> Array:
    """The feeding level at which fish of weight ``w`` (g) eat ``ration`` (g per fish per day):
    ration / (the maximal ration), the inverse of :func:`aquajax.sim.growth.daily_ration`, clipped to the
    feeding grid's range."""
    f = ration / growth.daily_ration(w, 1.0, params.growth)
    return jnp.clip(f, params.feed_levels[0], params.feed_levels[-1])


def table_rollout(
    params: env.EnvParams,
    config: env.EnvConfig,
    upper_g: Array,
    percent: Array,
    temperature: Array,
    plant: env.EnvParams | None = None,
) -> Rollout:
    """Feed by the table at the weight measured each day."""
    plant = params if plant is None else plant

    def decide(memory, state):
        return memory, table_level(state.w, upper_g, percent, params), temperature

    rollout, _ = evaluate.control_rollout(decide, None, plant, config)
    return rollout


def constant_rollout(params: env.EnvParams, config: env.EnvConfig, f: Array, temperature: Array,
                     plant: env.EnvParams | None = None) -> Rollout:
    """Feed the constant level ``f`` every day."""
    plant = params if plant is None else plant
    rollout, _ = evaluate.control_rollout(lambda m, s: (m, f, temperature), None, plant, config)
    return rollout


def constant_level(params: env.EnvParams, config: env.EnvConfig, temperature: Array,
                   iterations: int = 40) -> Array:
    """The constant feeding level whose final weight is the reference's (bisection; the final
    weight rises with f)."""
    final = lambda f: constant_rollout(params, config, f, temperature).w[-1]  # noqa: E731
    return bisect(final, params.w_ref[config.horizon], params.feed_levels[0], params.feed_levels[-1], iterations)


def bisect(rising, target: Array, lo: Array, hi: Array, steps: int) -> Array:
    """The feeding level in [lo, hi] where ``rising(f)`` (a weight that rises with f) meets ``target``:
    ``steps`` halvings of the bracket, its midpoint (a bound's neighbourhood if none meets it)."""

    def halve(_, bounds):
        lo, hi = bounds
        mid = 0.5 * (lo + hi)
        short = rising(mid) < target
        return jnp.where(short, mid, lo), jnp.where(short, hi, mid)

    lo, hi = jax.lax.fori_loop(0, steps, halve, (lo, hi))
    return 0.5 * (lo + hi)
