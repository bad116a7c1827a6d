"""Growth models of Nile tilapia: the registry, and what every command asks of a model.

A model is a module (:mod:`aquajax.sim.yang`, the paper's and the default;
:mod:`aquajax.sim.bioenergetics`, the Wisconsin model of Fish Bioenergetics 4.0) with its
coefficients (a frozen NamedTuple pytree whose leaves may carry a batch axis), named presets,
valid temperatures and a pure daily rate dw/dt that is affine in the feeding level f. A preset
names its model: ``growth=<preset>`` picks both. Adding a model is one module with those names
(see :data:`MODELS`) and one :func:`register` call.

Units: w in g, t in days, T in deg C, DO and UIA in mg/l, f the feeding level in (0, 1] (the
ration given over the model's maximal ration, :func:`daily_ration`).
"""

from __future__ import annotations

from types import ModuleType

import jax
import jax.numpy as jnp
import numpy as np

from aquajax.sim import bioenergetics, yang
from aquajax.sim.yang import GrowthParams, k, psi, sigma, tau, v  # noqa: F401  (the default model's terms)

Array = jax.Array

INTEGRATORS = ("euler", "rk4")

MODELS: dict[str, ModuleType] = {}
"""Name -> model module (:func:`register`). A module defines ``NAME``; ``Params``, its
coefficients (a NamedTuple: its presets' fields); ``PRESETS``; ``TEMPERATURE_RANGE``, the names
of the coefficients bounding the valid temperatures; ``WATER_FACTOR``, what ``water_factor``
computes as a message names it; ``DRAWN``, the consumption and maintenance coefficients a
disturbance draws; ``CALIBRATED`` and ``FITTABLE``, the coefficients a calibration fits by
default and those it may fit; ``TEMPERATURE_ORDER``, chains of temperatures that must stay in
increasing order (:func:`fitted_temperatures`); and the
functions ``validate``, ``temperature_range``, ``optimal_temperature``,
``oxygen_and_ammonia_limits``, ``max_ration``, ``dissolved_factors``, ``water_factor``,
``affine_rate``, ``growth_rate`` and ``daily_ration``."""

PRESET_MODELS: dict[str, str] = {}  # preset name -> its model's name
PRESETS: dict[str, dict[str, float]] = {}  # preset name -> coefficient values, every model's
_TYPES: dict[type, ModuleType] = {}  # coefficients' type -> model module


def register(model: ModuleType) -> None:
    """Add a growth model (a module as :data:`MODELS` describes) and its presets."""
    clash = sorted(set(model.PRESETS) & set(PRESETS))
    if model.NAME in MODELS or clash:
        raise ValueError(f"growth model {model.NAME!r} or its presets {clash} are already registered")
    MODELS[model.NAME] = model
    _TYPES[model.Params] = model
    for name, values in model.PRESETS.items():
        PRESET_MODELS[name], PRESETS[name] = model.NAME, values


register(yang)
register(bioenergetics)

Coefficients = yang.GrowthParams | bioenergetics.Params  # (type hints; a registered model's Params too)


def model_of(params: Coefficients) -> ModuleType:
    """The model module whose coefficients ``params`` are."""
    try:
        return _TYPES[type(params)]
    except KeyError:
        raise TypeError(f"{type(params).__name__} are no growth model's coefficients; models: {list(MODELS)}") from None


def presets_of(params: Coefficients) -> tuple[str, ...]:
    """The presets of ``params``'s model."""
    return tuple(model_of(params).PRESETS)


def all_fittable() -> tuple[str, ...]:
    """The coefficients a calibration may fit, of every model (each once)."""
    return tuple(dict.fromkeys(name for m in MODELS.values() for name in m.FITTABLE))


def fitted_temperatures(params: Coefficients) -> tuple[str, ...]:
    """The fittable coefficients of ``params``'s model that are temperatures: those in its ``TEMPERATURE_ORDER``."""
    model = model_of(params)
    return tuple(n for n in model.FITTABLE if any(n in chain for chain in model.TEMPERATURE_ORDER))


def all_fields() -> tuple[str, ...]:
    """The coefficients of every model, in the registry's order (each once)."""
    return tuple(dict.fromkeys(name for t in _TYPES for name in t._fields))


def fields(preset_name: str) -> tuple[str, ...]:
    """The coefficients of the preset's model (what ``growth.overrides`` may set)."""
    return tuple(_params_type(preset_name)._fields)


def _params_type(preset_name: str) -> type:
    return MODELS[PRESET_MODELS[preset_name]].Params


def preset(name: str, **overrides: float) -> Coefficients:
    """Growth coefficients of a named preset (of any model), with optional field overrides.

    Args:
      name: one of ``PRESETS`` ("paper", "thailand", "authors_code": Yang; "tilapia_fb4": bioenergetics).
      **overrides: field name -> value, e.g. ``rho=0.9``.

    Raises:
      ValueError: unknown preset or field, or values that break the model.
    """
    if name not in PRESETS:
        raise ValueError(f"unknown growth preset {name!r}; allowed: {sorted(PRESETS)}")
    allowed = fields(name)
    unknown = sorted(set(overrides) - set(allowed))
    if unknown:
        raise ValueError(f"unknown growth parameter(s) {unknown} for preset {name!r} (model "
                         f"{PRESET_MODELS[name]}); allowed: {list(allowed)}")
    values = dict(PRESETS[name], **{key: float(x) for key, x in overrides.items()})
    params = _params_type(name)(**values)
    validate(params)
    return params


def validate(params: Coefficients) -> None:
    """Raise ValueError (one line, naming the value) if the coefficients are unusable."""
    model_of(params).validate(params)


def temperature_range(params: Coefficients) -> tuple[float, float]:
    """(lowest, highest) temperature the model is valid for, degC (concrete coefficients)."""
    low, high = model_of(params).temperature_range(params)
    return float(low), float(high)


def temperature_range_text(params: Coefficients) -> str:
    """The valid temperatures as a message names them: ``[Tmin, Tmax] = [27.64, 31.76] C``."""
    low, high = temperature_range(params)
    names = model_of(params).TEMPERATURE_RANGE
    return f"[{names[0]}, {names[1]}] = [{low:g}, {high:g}] C"


def optimal_temperature(params: Coefficients) -> Array:
    """The temperature of fastest growth, degC."""
    return model_of(params).optimal_temperature(params)


def oxygen_and_ammonia_limits(params: Coefficients) -> tuple[float, float] | None:
    """(DO, mg/l, at or below which growth stops; UIA, mg/l, at or above which it stops), or None
    where the model ignores DO and UIA."""
    limits = model_of(params).oxygen_and_ammonia_limits(params)
    return None if limits is None else (float(limits[0]), float(limits[1]))


def max_ration(w: Array, params: Coefficients) -> Array:
    """The maximal daily ration of fish of weight ``w`` (g), a fraction of body weight per day."""
    return model_of(params).max_ration(w, params)


def dissolved_factors(DO: Array, UIA: Array, params: Coefficients) -> tuple[Array, Array]:
    """The factors in [0, 1] by which DO and UIA scale growth (ones for a model they do not act in)."""
    return model_of(params).dissolved_factors(DO, UIA, params)


def drawn(params: Coefficients) -> tuple[str, str]:
    """The names of the model's consumption and maintenance coefficients (a disturbance draws them)."""
    return model_of(params).DRAWN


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


# A water whose water_factor has a median over the culture days below this is reported by every command
# that takes water (the fish can hardly grow, whatever they are fed); a diagnostic, not part of the model.
NEAR_ZERO_GROWTH = 0.25


def water_factor(T: Array, DO: Array, UIA: Array, params: Coefficients) -> Array:
    """The share in [0, 1] of a fish's growth capacity at the optimal temperature, in clean,
    oxygenated water, that this water leaves it (0: it cannot grow, whatever it is fed)."""
    return model_of(params).water_factor(T, DO, UIA, params)


def affine_rate(w: Array, T: Array, DO: Array, UIA: Array, params: Coefficients) -> tuple[Array, Array]:
    """(gain per unit of feeding level, loss), g/day: dw/dt = gain * f - loss."""
    return model_of(params).affine_rate(w, T, DO, UIA, params)


def growth_rate(w: Array, f: Array, T: Array, DO: Array, UIA: Array, params: Coefficients) -> Array:
    """dw/dt in g/day for weight ``w`` (g) and feeding level ``f`` in (0, 1]."""
    check_inputs(w=w, f=f, T=T, DO=DO, UIA=UIA)
    return model_of(params).growth_rate(w, f, T, DO, UIA, params)


def integrate(
    w: Array,
    f: Array,
    T: Array,
    DO: Array,
    UIA: Array,
    params: Coefficients,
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


def daily_ration(w: Array, f: Array, params: Coefficients) -> Array:
    """Feed given per fish per day at feeding level ``f``, g."""
    return model_of(params).daily_ration(w, f, params)
