"""The Wisconsin bioenergetics model, as Fish Bioenergetics 4.0 documents it.

Deslauriers, Chipps, Breck, Rice and Madenjian (2017), Fisheries 42:586-596; the equations of
Hanson, Johnson, Schindler and Kitchell (1997), Fish Bioenergetics 3.0. Mass-specific daily
rates, w in g wet weight, T in degC:

    Cmax = CA w^CB                       maximum consumption, g food / g fish / day
    C    = f Cmax fc(T)                  consumption: f, the feeding level, is FB4's proportion p
    R    = RA w^RB fr(T) ACT             respiration, g O2 / g / day (13,560 J per g O2)
    F    = FA C,  U = UA (C - F),  S = SDA (C - F)   egestion, excretion, specific dynamic action
    dw/dt = w (C ED_food - R 13560 - (F + U + S) ED_food) / ED_fish

fc and fr are the temperature function of "equation 2" (Kitchell, Stewart and Weininger 1977)
for warm-water fish: with V = (TM - T) / (TM - TO), Z = ln(Q) (TM - TO), Y = ln(Q) (TM - TO + 2)
and X = Z^2 (1 + (1 + 40 / Y)^0.5)^2 / 400, f(T) = V^X exp(X (1 - V)), 0 at T >= TM.

The ration offered is ``f Cmax w`` g per fish per day (:func:`daily_ration`); the fish eat
``f Cmax fc(T) w`` of it: away from CTO they eat less than is given. The model has no response
to DO or UIA. Powers go through :mod:`aquajax.sim.exactmath` (the same bits in any batch). A
growth model of :mod:`aquajax.sim.growth`'s registry.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp

from aquajax.sim import exactmath

Array = jax.Array

NAME = "bioenergetics"
TEMPERATURE_RANGE = ("T_low", "CTM")  # the coefficients bounding the valid temperatures
WATER_FACTOR = "fc(T)"  # what water_factor computes, as messages name it
DRAWN = ("CA", "RA")  # the coefficients disturbance.h_rel_sd and kmin_rel_sd draw: consumption, maintenance
# aquajax-calibrate's, on a log scale within bounds (FA, UA and SDA, shares below 1, are not). Records give
# the ration eaten in grams, so CA (the ceiling) moves a fit only where fish are fed to it: ED_food,
# the energy a gram of feed brings, is the consumption side's coefficient a fit can see.
# The temperature functions' optima and maxima too (each moving less than half the gap to its neighbours:
# T_low < CTO < CTM, RTO < RTM hold); not CQ and RQ, whose log-scale bounds would let them below 1, where
# equation 2 is undefined.
FITTABLE = ("ED_food", "RA", "CA", "CB", "RB", "CTO", "CTM", "RTO", "RTM")
CALIBRATED = ("ED_food", "RA")  # what a calibration fits by default: the gain of a gram eaten, and maintenance
TEMPERATURE_ORDER = (("T_low", "CTO", "CTM"), ("RTO", "RTM"))  # temperatures that stay in increasing order
OXYCALORIFIC = 13560.0  # J per g O2 respired (Hanson et al. 1997)


class Params(NamedTuple):
    """Coefficients of the bioenergetics model (all scalars, or arrays with a batch axis)."""

    CA: float  # intercept of maximum consumption, g/g/day at 1 g
    CB: float  # weight exponent of maximum consumption, -
    CQ: float  # consumption's Q10-like rate at low temperatures, -
    CTO: float  # optimal temperature of consumption, degC
    CTM: float  # maximum temperature of consumption, degC (none above it)
    RA: float  # intercept of respiration, g O2/g/day at 1 g
    RB: float  # weight exponent of respiration, -
    RQ: float  # respiration's Q10-like rate, -
    RTO: float  # optimal (highest-rate) temperature of respiration, degC
    RTM: float  # maximum temperature of respiration, degC
    ACT: float  # activity multiplier of respiration, -
    SDA: float  # specific dynamic action, share of assimilated energy, -
    FA: float  # egestion, share of consumption, -
    UA: float  # excretion, share of assimilated consumption, -
    ED_fish: float  # energy density of the fish, J/g wet weight
    ED_food: float  # energy density of the feed as fed, J/g
    T_low: float  # lowest temperature the parameter set is used at, degC (below it: an error)
    w_floor: float  # smallest weight the integrator returns, g


PRESETS: dict[str, dict[str, float]] = {
    # FB4's parameter table (Parameters_official.csv), "Tilapia (adult)", after Nitithamyong
    # (1988). ED_food: the gross energy of a 30-35 % protein tilapia grower pellet, about 18 kJ/g
    # (an aquajax default, not part of the published set: set it to your feed's). T_low: the
    # parameter set's use is limited to warm water, 15 C (an aquajax default).
    "tilapia_fb4": dict(CA=0.15, CB=-0.36, CQ=2.5, CTO=30.0, CTM=37.0, RA=0.0274, RB=-0.348, RQ=2.3, RTO=37.0,
                        RTM=41.0, ACT=1.0, SDA=0.1, FA=0.194, UA=0.028, ED_fish=5442.0, ED_food=18000.0,
                        T_low=15.0, w_floor=1e-3),
}


def validate(params: Params) -> None:
    """Raise ValueError (one line, naming the value) if the coefficients are unusable."""
    p = params
    if not p.T_low < p.CTO < p.CTM:
        raise ValueError(f"need T_low < CTO < CTM, got T_low={p.T_low}, CTO={p.CTO}, CTM={p.CTM}")
    if not p.RTO < p.RTM:
        raise ValueError(f"need RTO < RTM, got RTO={p.RTO}, RTM={p.RTM}")
    for field in ("CA", "CQ", "RA", "RQ", "ACT", "ED_fish", "ED_food", "w_floor"):
        if not getattr(p, field) > 0:
            raise ValueError(f"growth parameter {field}={getattr(p, field)} must be > 0")
    for field in ("SDA", "FA", "UA"):
        if not 0 <= getattr(p, field) < 1:
            raise ValueError(f"growth parameter {field}={getattr(p, field)} must be in [0, 1)")


def temperature_range(params: Params) -> tuple[Array, Array]:
    """The temperatures (degC) the model is used at: [T_low, CTM] (no consumption above CTM)."""
    return params.T_low, params.CTM


def optimal_temperature(params: Params) -> Array:
    """The temperature of fastest consumption, degC: CTO."""
    return params.CTO


def oxygen_and_ammonia_limits(params: Params) -> None:
    """None: the model has no response to DO or UIA."""
    return None


def max_ration(w: Array, params: Params) -> Array:
    """The maximal daily ration, a fraction of body weight per day: Cmax(w)."""
    return cmax(w, params)


def dissolved_factors(DO: Array, UIA: Array, params: Params) -> tuple[Array, Array]:
    """(1, 1): DO and UIA do not act."""
    return jnp.ones_like(DO), jnp.ones_like(UIA)


def equation_2(T: Array, TM: Array, TO: Array, Q: Array) -> Array:
    """The warm-water temperature function of Kitchell et al. (1977) in [0, 1]; 1 at TO, 0 at T >= TM."""
    V = (TM - T) / (TM - TO)
    Z = exactmath.log(Q) * (TM - TO)
    Y = exactmath.log(Q) * (TM - TO + 2.0)
    X = Z**2 * (1.0 + jnp.sqrt(1.0 + 40.0 / Y)) ** 2 / 400.0
    safe = jnp.maximum(V, 1e-30)
    return jnp.where(V > 0, exactmath.exp(X * exactmath.log(safe) + X * (1.0 - safe)), 0.0)


def fc(T: Array, params: Params) -> Array:
    """Temperature factor of consumption, in [0, 1]."""
    return equation_2(T, params.CTM, params.CTO, params.CQ)


def fr(T: Array, params: Params) -> Array:
    """Temperature factor of respiration, in [0, 1]."""
    return equation_2(T, params.RTM, params.RTO, params.RQ)


def cmax(w: Array, params: Params) -> Array:
    """Maximum consumption, g food / g fish / day."""
    return params.CA * exactmath.exp(params.CB * exactmath.log(jnp.maximum(w, params.w_floor)))


def respiration(w: Array, T: Array, params: Params) -> Array:
    """Respiration, g O2 / g fish / day."""
    log_w = exactmath.log(jnp.maximum(w, params.w_floor))
    return params.RA * exactmath.exp(params.RB * log_w) * fr(T, params) * params.ACT


def water_factor(T: Array, DO: Array, UIA: Array, params: Params) -> Array:
    """fc(T) in [0, 1]: the share of its maximum consumption the water lets a fish eat (DO and UIA
    do not act)."""
    return fc(T, params) * jnp.ones_like(DO) * jnp.ones_like(UIA)


def affine_rate(w: Array, T: Array, DO: Array, UIA: Array, params: Params) -> tuple[Array, Array]:
    """(gain per unit of f, loss), g/day: dw/dt = gain * f - loss. Of the energy eaten, a share FA
    is egested and of the rest UA + SDA lost, so ``(1 - FA)(1 - UA - SDA)`` is kept."""
    p = params
    kept = (1.0 - p.FA) * (1.0 - p.UA - p.SDA)
    gain = w * cmax(w, p) * fc(T, p) * p.ED_food * kept / p.ED_fish
    loss = w * respiration(w, T, p) * OXYCALORIFIC / p.ED_fish
    return gain * jnp.ones_like(DO) * jnp.ones_like(UIA), loss


def growth_rate(w: Array, f: Array, T: Array, DO: Array, UIA: Array, params: Params) -> Array:
    """dw/dt in g/day for weight ``w`` (g) and feeding level ``f`` in (0, 1]."""
    gain, loss = affine_rate(w, T, DO, UIA, params)
    return gain * f - loss


def daily_ration(w: Array, f: Array, params: Params) -> Array:
    """Feed given per fish per day, g: ``f Cmax(w) w``."""
    return f * max_ration(w, params) * w
