"""Bioenergetic growth model of Nile tilapia (paper eq. 1-3, after Yang Yi 1998).

    dw/dt = Psi(f, T, DO) * v(UIA) * w^m  -  k(T) * w^n
    Psi   = h * rho * f * b * (1 - a) * tau(T) * sigma(DO)
    k(T)  = kmin * exp(j * (T - Tmin))

Units: w in g, t in days, T in deg C, DO and UIA in mg/l, f the relative
feeding rate in (0, 1] (daily ration / maximal ration, the maximal ration being
``ration_max`` = 3 % of body weight per day).

Every function is pure, jittable and broadcasts over its array arguments; the
parameters are a frozen pytree (:class:`GrowthParams`) whose leaves may carry a
batch axis, so a grid of growth coefficients is one ``vmap``.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from aquajax import exactmath

Array = jax.Array

INTEGRATORS = ("euler", "rk4")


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


def preset(name: str, **overrides: float) -> GrowthParams:
    """Growth coefficients of a named preset, with optional field overrides.

    Args:
      name: one of ``PRESETS`` ("paper", "thailand", "authors_code").
      **overrides: field name -> value, e.g. ``rho=0.9``.

    Raises:
      ValueError: unknown preset or field, or values that break the model.
    """
    if name not in PRESETS:
        raise ValueError(f"unknown growth preset {name!r}; allowed: {sorted(PRESETS)}")
    unknown = sorted(set(overrides) - set(GrowthParams._fields))
    if unknown:
        raise ValueError(
            f"unknown growth parameter(s) {unknown}; allowed: {list(GrowthParams._fields)}"
        )
    values = dict(PRESETS[name], **{k: float(v) for k, v in overrides.items()})
    params = GrowthParams(**values)
    validate(params)
    return params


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


def check_inputs(**values) -> None:
    """Raise ValueError (one line, naming the value) for concrete inputs outside the model's domain.

    Checks ``w`` > 0 g, ``f`` in (0, 1], ``DO``/``UIA`` >= 0 and finite ``T``;
    traced values (inside jit) are skipped, so call sites stay jittable.
    """
    domains = {
        "w": (lambda x: x > 0, "> 0 g"),
        "f": (lambda x: (x > 0) & (x <= 1), "in (0, 1]"),
        "T": (lambda x: np.isfinite(x), "finite (degC)"),
        "DO": (lambda x: x >= 0, ">= 0 mg/l"),
        "UIA": (lambda x: x >= 0, ">= 0 mg/l"),
    }
    for name, value in values.items():
        if isinstance(value, jax.core.Tracer):
            continue
        x = np.asarray(value, dtype=float)
        ok, allowed = domains[name]
        bad = ~(np.isfinite(x) & ok(x))
        if np.any(bad):
            raise ValueError(f"{name}={x[bad].flat[0]} is outside the allowed range: {allowed}")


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
    check_inputs(w=w, f=f, T=T, DO=DO, UIA=UIA)
    p = params
    # w^m as exp(m log w): vectorised, unlike a power; exactmath's exp and log give each run the
    # same bits in any batch (jnp's do not, see aquajax.exactmath).
    log_w = exactmath.log(jnp.maximum(w, p.w_floor))
    return psi(f, T, DO, p) * v(UIA, p) * exactmath.exp(p.m * log_w) - k(T, p) * exactmath.exp(p.n * log_w)


def integrate(
    w: Array,
    f: Array,
    T: Array,
    DO: Array,
    UIA: Array,
    params: GrowthParams,
    days: Array | float = 1.0,
    substeps: int = 1,
    method: str = "euler",
) -> Array:
    """Advance the weight over ``days`` with inputs held constant.

    Args:
      w: weight, g (any shape; the inputs broadcast against it).
      f, T, DO, UIA: feeding level, temperature (degC), DO and UIA (mg/l).
      params: growth coefficients.
      days: length of the step, days (the paper: 1; the authors' code: 7).
      substeps: number of equal sub-steps (static).
      method: "euler" (the paper's daily Euler step) or "rk4" (static).

    Returns:
      The weight after the step, g, floored at ``params.w_floor``.
    """
    if method not in INTEGRATORS:
        raise ValueError(f"unknown integrator {method!r}; allowed: {list(INTEGRATORS)}")
    if not (isinstance(substeps, int) and substeps >= 1):
        raise ValueError(f"substeps={substeps!r} must be an integer >= 1")
    check_inputs(w=w, f=f, T=T, DO=DO, UIA=UIA)
    h = days / substeps

    def rate(x):
        return growth_rate(x, f, T, DO, UIA, params)

    def one(x):
        if method == "euler":
            x = x + h * rate(x)
        else:
            k1 = rate(x)
            k2 = rate(x + 0.5 * h * k1)
            k3 = rate(x + 0.5 * h * k2)
            k4 = rate(x + h * k3)
            x = x + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
        return jnp.maximum(x, params.w_floor)

    if substeps == 1:
        return one(w)
    shape = jnp.broadcast_shapes(*(jnp.shape(x) for x in (w, f, T, DO, UIA, days)))
    w = jnp.broadcast_to(jnp.asarray(w, jnp.float32), shape)
    return jax.lax.fori_loop(0, substeps, lambda _, x: one(x), w)


def daily_ration(w: Array, f: Array, params: GrowthParams) -> Array:
    """Feed given per fish per day, g: ``ration_max * f * w``."""
    return params.ration_max * f * w
