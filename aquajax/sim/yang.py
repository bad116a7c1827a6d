"""The Yang growth model of Nile tilapia (paper eq. 1-3, after Yang Yi 1998): aquajax's default.

    dw/dt = Psi(f, T, DO) * v(UIA) * w^m  -  k(T) * w^n
    Psi   = h * rho * f * b * (1 - a) * tau(T) * sigma(DO)
    k(T)  = kmin * exp(j * (T - Tmin))

Units: w in g, t in days, T in deg C, DO and UIA in mg/l, f the relative
feeding rate in (0, 1] (daily ration / maximal ration, the maximal ration being
``ration_max`` = 3 % of body weight per day). A growth model of
:mod:`aquajax.sim.growth`'s registry: its coefficients, presets, valid
temperatures and daily rate.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp

from aquajax.sim import exactmath

Array = jax.Array

NAME = "yang"
TEMPERATURE_RANGE = ("Tmin", "Tmax")  # the coefficients bounding the valid temperatures
WATER_FACTOR = "tau(T) sigma(DO) v(UIA)"  # what water_factor computes, as messages name it
DRAWN = ("h", "kmin")  # the coefficients disturbance.h_rel_sd and kmin_rel_sd draw: consumption, maintenance
CALIBRATED = ("h", "kmin")  # what a calibration fits by default
FITTABLE = ("h", "kmin", "m", "n", "b", "a", "rho", "j", "kappa", "Topt", "Tmin", "Tmax")  # aquajax-calibrate's
TEMPERATURE_ORDER = (("Tmin", "Topt", "Tmax"),)  # temperatures that stay in increasing order, each chain (in a fit too)


class GrowthParams(NamedTuple):
    """Coefficients of the growth model (all scalars, or arrays with a batch axis)."""

    m: float  # exponent of body weight for net anabolism, -
    n: float  # exponent of body weight for fasting catabolism, -
    b: float  # efficiency of food assimilation, -
    a: float  # fraction of the food assimilated lost to feeding catabolism, -
    h: float  # coefficient of food consumption, g^(1-m)/day
    rho: float  # photoperiod factor (1 = 12 h light), -
    kmin: float  # coefficient of fasting catabolism at Tmin, g^(1-n)/day
    j: float  # temperature coefficient of fasting catabolism, 1/degC
    Topt: float  # optimal temperature, degC
    Tmin: float  # lower temperature of the tau curve, degC
    Tmax: float  # upper temperature of the tau curve, degC
    kappa: float  # steepness of the tau curve, -
    DOcrit: float  # dissolved oxygen above which sigma = 1, mg/l
    DOmin: float  # dissolved oxygen below which sigma = 0, mg/l
    UIAcrit: float  # un-ionised ammonia below which v = 1, mg/l
    UIAmax: float  # un-ionised ammonia above which v = 0, mg/l
    ration_max: float  # maximal daily ration as a fraction of body weight, 1/day
    w_floor: float  # smallest weight the integrator returns (keeps w^m finite), g
    apply_do_uia: float  # 1: sigma(DO) and v(UIA) act (the paper); 0: ignored (authors' code)
    swap_tau_denominators: float  # 1: the authors' code's exchanged tau denominators; 0: paper


Params = GrowthParams  # the registry's name for a model's coefficients

_TABLE2 = dict(
    m=0.67, n=0.81, b=0.62, a=0.53, h=0.8, rho=1.0, kmin=0.00133, j=0.0132,
    kappa=4.6, UIAcrit=0.06, UIAmax=1.4, ration_max=0.03, w_floor=1e-3,
    # Table 2 lists DOcrit 0.3 and DOmin 1.0; the equation needs DOcrit > DOmin,
    # so the two are swapped back to Yang's values (docs/model.md).
    DOcrit=1.0, DOmin=0.3, apply_do_uia=1.0, swap_tau_denominators=0.0,
)

PRESETS: dict[str, dict[str, float]] = {
    # Table 2 of the paper as printed (DO thresholds corrected).
    "paper": dict(_TABLE2, Topt=33.0, Tmin=24.0, Tmax=40.0),
    # Temperature calibration the paper's simulations use (cage at 29.7 C, tank
    # temperatures in [29.6, 30.7] C): that of the authors' public code.
    "thailand": dict(_TABLE2, Topt=29.7, Tmin=27.64, Tmax=31.76),
    # The formula of the authors' public code (docs/configuration.md, "The MDP presets"): h not
    # applied, sigma and v not applied, rho = day length / 12 on day 172 at
    # latitude 21.4858 N, tau denominators exchanged. Compatibility only.
    "authors_code": dict(
        _TABLE2, Topt=29.7, Tmin=27.64, Tmax=31.76, h=1.0, rho=1.107,
        apply_do_uia=0.0, swap_tau_denominators=1.0,
    ),
}


def validate(params: GrowthParams) -> None:
    """Raise ValueError (one line, naming the value) if the coefficients are unusable."""
    p = params
    if not p.Tmin < p.Topt < p.Tmax:
        raise ValueError(f"need Tmin < Topt < Tmax, got Tmin={p.Tmin}, Topt={p.Topt}, Tmax={p.Tmax}")
    if not p.DOmin < p.DOcrit:
        raise ValueError(f"need DOmin < DOcrit, got DOmin={p.DOmin}, DOcrit={p.DOcrit}")
    if not p.UIAcrit < p.UIAmax:
        raise ValueError(f"need UIAcrit < UIAmax, got UIAcrit={p.UIAcrit}, UIAmax={p.UIAmax}")
    for field in ("m", "n", "b", "h", "kmin", "kappa", "ration_max", "w_floor"):
        if not getattr(p, field) > 0:
            raise ValueError(f"growth parameter {field}={getattr(p, field)} must be > 0")
    if not 0 <= p.a < 1:
        raise ValueError(f"growth parameter a={p.a} must be in [0, 1)")
    if not 0 <= p.rho <= 2:
        raise ValueError(f"photoperiod factor rho={p.rho} must be in [0, 2]")
    for field in ("apply_do_uia", "swap_tau_denominators"):
        if getattr(p, field) not in (0.0, 1.0):
            raise ValueError(f"growth switch {field}={getattr(p, field)} must be 0 or 1")


def temperature_range(params: GrowthParams) -> tuple[Array, Array]:
    """The temperatures (degC) the model is valid for: tau's [Tmin, Tmax]."""
    return params.Tmin, params.Tmax


def optimal_temperature(params: GrowthParams) -> Array:
    """The temperature of fastest growth, degC: Topt."""
    return params.Topt


def oxygen_and_ammonia_limits(params: GrowthParams) -> tuple[Array, Array] | None:
    """(DOmin, UIAmax) in mg/l: at or beyond them growth stops; None where the model ignores DO and UIA."""
    return params.DOmin, params.UIAmax


def max_ration(w: Array, params: GrowthParams) -> Array:
    """The maximal daily ration, a fraction of body weight per day: ``ration_max``."""
    return params.ration_max * jnp.ones_like(w)


def dissolved_factors(DO: Array, UIA: Array, params: GrowthParams) -> tuple[Array, Array]:
    """(sigma(DO), v(UIA)), each in [0, 1]."""
    return sigma(DO, params), v(UIA, params)


def tau(T: Array, params: GrowthParams) -> Array:
    """Temperature factor tau(T) in (0, 1]; 1 at Topt."""
    p = params
    above = (T - p.Topt) / jnp.where(p.swap_tau_denominators > 0, p.Topt - p.Tmin, p.Tmax - p.Topt)
    below = (p.Topt - T) / jnp.where(p.swap_tau_denominators > 0, p.Tmax - p.Topt, p.Topt - p.Tmin)
    x = jnp.where(T > p.Topt, above, below)
    return exactmath.exp(-p.kappa * x**4)


def sigma(DO: Array, params: GrowthParams) -> Array:
    """Dissolved-oxygen factor sigma(DO) in [0, 1]: 0 below DOmin, linear, 1 above DOcrit."""
    p = params
    ramp = (DO - p.DOmin) / (p.DOcrit - p.DOmin)
    value = jnp.where(DO > p.DOcrit, 1.0, jnp.where(DO > p.DOmin, ramp, 0.0))
    return jnp.where(p.apply_do_uia > 0, value, 1.0)


def v(UIA: Array, params: GrowthParams) -> Array:
    """Un-ionised ammonia factor v(UIA) in [0, 1]: 1 below UIAcrit, linear, 0 above UIAmax."""
    p = params
    ramp = (p.UIAmax - UIA) / (p.UIAmax - p.UIAcrit)
    value = jnp.where(UIA < p.UIAcrit, 1.0, jnp.where(UIA < p.UIAmax, ramp, 0.0))
    return jnp.where(p.apply_do_uia > 0, value, 1.0)


def water_factor(T: Array, DO: Array, UIA: Array, params: GrowthParams) -> Array:
    """tau(T) sigma(DO) v(UIA) in [0, 1]: the share of a fish's anabolism at Topt in clean,
    oxygenated water that this water leaves it (0: it cannot grow, whatever it is fed)."""
    return tau(T, params) * sigma(DO, params) * v(UIA, params)


def k(T: Array, params: GrowthParams) -> Array:
    """Coefficient of fasting catabolism k(T), g^(1-n)/day."""
    return params.kmin * exactmath.exp(params.j * (T - params.Tmin))


def psi(f: Array, T: Array, DO: Array, params: GrowthParams) -> Array:
    """Coefficient of net anabolism Psi(f, T, DO), g^(1-m)/day."""
    p = params
    return p.h * p.rho * f * p.b * (1.0 - p.a) * tau(T, p) * sigma(DO, p)


def growth_rate(
    w: Array, f: Array, T: Array, DO: Array, UIA: Array, params: GrowthParams
) -> Array:
    """dw/dt in g/day (eq. 1) for weight ``w`` (g) and feeding level ``f`` in (0, 1]."""
    p = params
    # w^m as exp(m log w): vectorised, unlike a power; exactmath's exp and log give each run the
    # same bits in any batch (jnp's do not, see aquajax.sim.exactmath).
    log_w = exactmath.log(jnp.maximum(w, p.w_floor))
    return psi(f, T, DO, p) * v(UIA, p) * exactmath.exp(p.m * log_w) - k(T, p) * exactmath.exp(p.n * log_w)


def affine_rate(w: Array, T: Array, DO: Array, UIA: Array, params: GrowthParams) -> tuple[Array, Array]:
    """(gain per unit of f, loss), g/day: dw/dt = gain * f - loss."""
    p = params
    return psi(1.0, T, DO, p) * v(UIA, p) * w**p.m, k(T, p) * w**p.n


def daily_ration(w: Array, f: Array, params: GrowthParams) -> Array:
    """Feed given per fish per day, g: ``ration_max * f * w``."""
    return params.ration_max * f * w
