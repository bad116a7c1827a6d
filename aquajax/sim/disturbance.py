"""Disturbance scenarios: n randomly disturbed copies of an environment's parameters.

A :class:`Scenario` says how far real cages and tanks stray from the nominal model
(constant 29.7 C, non-limiting water, Table 2 coefficients, stocking at the reference's first
weight); :func:`draw` turns one :class:`aquajax.sim.env.EnvParams` into ``n`` disturbed copies, one
per cage (or tank), for testing a policy's robustness. Every leaf of the result has a leading
axis ``n``; leaves that no active kind touches are the nominal values broadcast, bit for bit
(the ``none`` scenario returns ``n`` exact copies). The conf group ``conf/disturbance/`` holds
one scenario per name in :data:`NAMES` (``aquajax-train disturbance=all``; the section is
``cfg.disturbance``, read with :func:`from_config`).

Units: temperatures degC, DO and UIA mg/l, durations and days in days (one forcing value per
day, day 0 = the first reference day), weights g; relative sds are dimensionless. A zero sd,
amplitude or event rate switches its kind off.

Kinds and the choices made:

- **Temperature** (cages only). ``T_d = T_nominal_d + offset + A cos(2 pi (d - phase) / 365)
  + x_d``, then clipped into the growth preset's ``[Tmin, Tmax]`` (``params.growth``): a
  disturbed temperature is never outside the model's domain and never NaN (a clipped day sits
  at the edge of the tau curve, where growth is slow). ``offset ~ N(0, temperature_offset_sd^2)``
  is one constant per cage (site, depth, shading). ``x`` is a stationary AR(1) per cage:
  ``x_0 ~ N(0, sd^2)``, ``x_d = rho x_{d-1} + sqrt(1 - rho^2) sd eps_d`` (``lax.scan``), so
  ``sd(x_d) = temperature_ar1_sd`` on every day and ``corr(x_d, x_{d-1}) = rho``. The seasonal
  swing peaks on day ``seasonal_phase_day`` of the culture period; a negative phase draws one
  phase per cage uniformly in [0, 365) (cages stocked at different times of the year). For
  ``system="tank"`` the temperature is an action, so every temperature field is ignored and
  ``forcing.T`` stays nominal.
- **Oxygen**. Per cage ``K ~ Poisson(do_events)`` episodes (by inverse CDF, truncated at
  :data:`MAX_EVENTS` = 16, a static bound: the tail mass counts as 16 episodes; with the
  validated rate <= 8, P(K > 16) < 0.5 %; at the default rate 3 it is ~1e-7), each starting
  on a day drawn uniformly over the forcing's days and lasting ``do_event_days`` days (an
  episode running past the last day is cut there), with one DO level per episode, uniform in
  ``[do_low, do_high]``. On a day covered by episodes DO is ``min(nominal, lowest covering
  level)`` (an episode never raises DO), clipped to >= 0. Below the preset's DOmin sigma = 0:
  growth stops for those days, nothing is NaN. A day ``d`` of ``D`` is then covered with
  probability ``1 - exp(-do_events * c_d / D)``, ``c_d = min(d, do_event_days - 1) + 1`` the
  number of start days whose episode covers it (Poisson thinning).
- **Ammonia**. The same with UIA: ``max(nominal, highest covering level)``, clipped to
  >= 0; above the preset's UIAmax v = 0 (growth stops, nothing is NaN).
- **Coefficients**. ``h`` and ``kmin`` of each cage are multiplied by independent lognormal
  factors ``exp(s z - s^2 / 2)``, ``z ~ N(0, 1)``, ``s`` = ``h_rel_sd`` or ``kmin_rel_sd``:
  always > 0, mean exactly 1, ``sd(log factor) = s`` (the factor's own sd is
  ``sqrt(exp(s^2) - 1)``, 10.03 % for s = 10 %). The other coefficients stay nominal.
- **Stocking**. ``w0 = w_ref[0] * exp(s z - s^2 / 2)``, ``s = stocking_rel_sd``, floored at
  the preset's ``w_floor``. The reference ``w_ref`` stays nominal: it is the target.

Randomness: every draw comes from ``key``. Each kind has its own stream,
``fold_in(key, stream)`` with a fixed stream number per kind (:data:`_STREAMS`), and cage ``i``
uses ``fold_in(stream_key, i)``: the same key gives identical copies, switching one kind off
(or changing its size) leaves the other kinds' draws unchanged, and cage ``i``'s draw does
not depend on ``n`` (the first 10 of 4096 copies are the 10 copies).

Forcing length: the forcing normally covers the culture period (``horizon + 1`` days, as
:func:`aquajax.config.resolve` builds it). A shorter forcing (e.g. ``forcing.constant(1)``)
means its last value holds to the end; when a forcing kind is active, the three forcing arrays
are first extended to ``len(w_ref)`` days with their last value (what the environment would
read anyway), so that episodes and noise fall on every culture day.

:func:`draw` is jittable with ``n`` and ``system`` static and the scenario static (a
:class:`Scenario` of floats, ints and a str is hashable)::

    fast = jax.jit(disturbance.draw, static_argnames=("scenario", "n", "system"))

A scenario whose numbers are traced (a :class:`Scenario` built inside the jitted function
from traced numbers) also works: kinds are then switched with ``jnp.where`` rather than skipped. ``params`` is one
run's parameters (scalar growth leaves, 1-D forcing and reference), as ``config.resolve``
returns in ``setup.params.env``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from aquajax.sim import env, growth

Array = jax.Array


class Scenario(NamedTuple):
    """A disturbance scenario; zero means no disturbance of that kind (see the module docstring)."""

    name: str
    temperature_offset_sd: float  # degC, sd of a per-cage constant offset (cages only)
    temperature_ar1_sd: float  # degC, stationary sd of daily AR(1) noise (cages only)
    temperature_ar1_rho: float  # AR(1) day-to-day correlation in [0, 1)
    seasonal_amplitude: float  # degC, amplitude of a sinusoidal seasonal swing, period 365 days (cages only)
    seasonal_phase_day: float  # day of the culture period where the swing peaks; drawn uniformly per cage if < 0
    do_events: float  # expected number of low-oxygen episodes per culture period (Poisson)
    do_event_days: int  # length of each episode, days
    do_low: float  # mg/l, DO during an episode, drawn uniformly in [do_low, do_high]
    do_high: float  # mg/l
    uia_events: float  # expected number of high-ammonia episodes per culture period (Poisson)
    uia_event_days: int  # length of each episode, days
    uia_low: float  # mg/l, UIA during an episode, uniform in [uia_low, uia_high]
    uia_high: float  # mg/l
    h_rel_sd: float  # sd of log of the per-cage factor on the food-consumption coefficient h
    kmin_rel_sd: float  # sd of log of the per-cage factor on kmin
    stocking_rel_sd: float  # sd of log of the per-cage factor on the stocking weight w_ref[0]


NAMES = ("none", "temperature", "oxygen", "ammonia", "coefficients", "stocking", "all")

MAX_EVENTS = 16  # static bound on the episodes of one kind per cage (the Poisson count is truncated)
MAX_EVENT_RATE = 8.0  # largest allowed do_events / uia_events
DAYS_PER_YEAR = 365.0  # period of the seasonal swing, days

# Stream number of each kind of draw (fold_in of the caller's key); fixed forever so that
# results stay reproducible and kinds independent.
_STREAMS = {
    "temperature_offset": 1,
    "temperature_ar1": 2,
    "seasonal_phase": 3,
    "oxygen": 4,
    "ammonia": 5,
    "h": 6,
    "kmin": 7,
    "stocking": 8,
}

_INF = math.inf
# key -> (low, high, low inclusive, high inclusive, unit/meaning) of the allowed range.
_RANGES: dict[str, tuple[float, float, bool, bool, str]] = {
    "temperature_offset_sd": (0.0, 5.0, True, True, "degC"),
    "temperature_ar1_sd": (0.0, 5.0, True, True, "degC"),
    "temperature_ar1_rho": (0.0, 1.0, True, False, "day-to-day correlation"),
    "seasonal_amplitude": (0.0, 15.0, True, True, "degC"),
    "seasonal_phase_day": (-_INF, DAYS_PER_YEAR, False, False, "day; negative = drawn uniformly per cage"),
    "do_events": (0.0, MAX_EVENT_RATE, True, True, "expected episodes per culture period"),
    "do_event_days": (0.0, _INF, True, False, "whole days"),
    "do_low": (0.0, _INF, True, False, "mg/l"),
    "do_high": (0.0, _INF, True, False, "mg/l"),
    "uia_events": (0.0, MAX_EVENT_RATE, True, True, "expected episodes per culture period"),
    "uia_event_days": (0.0, _INF, True, False, "whole days"),
    "uia_low": (0.0, _INF, True, False, "mg/l"),
    "uia_high": (0.0, _INF, True, False, "mg/l"),
    "h_rel_sd": (0.0, 1.0, True, True, "relative sd"),
    "kmin_rel_sd": (0.0, 1.0, True, True, "relative sd"),
    "stocking_rel_sd": (0.0, 1.0, True, True, "relative sd"),
}
_INTEGERS = ("do_event_days", "uia_event_days")

NONE = Scenario("none", *(0 if k in _INTEGERS else 0.0 for k in Scenario._fields[1:]))


def _range_text(key: str) -> str:
    lo, hi, lo_in, hi_in, unit = _RANGES[key]
    left = "[" if lo_in else "("
    right = "]" if hi_in else ")"
    fmt = lambda x: "inf" if x == _INF else "-inf" if x == -_INF else f"{x:g}"  # noqa: E731
    return f"{left}{fmt(lo)}, {fmt(hi)}{right} ({unit})"


def _check_value(key: str, value: Any) -> float | int:
    name = f"disturbance.{key}"
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ValueError(f"{name}={value!r} must be a number in {_range_text(key)}")
    x = float(value)
    if not math.isfinite(x):
        raise ValueError(f"{name}={value!r} must be finite, in {_range_text(key)}")
    lo, hi, lo_in, hi_in, _ = _RANGES[key]
    if not ((x >= lo if lo_in else x > lo) and (x <= hi if hi_in else x < hi)):
        raise ValueError(f"{name}={value!r} is outside the allowed range {_range_text(key)}")
    if key in _INTEGERS:
        if x != int(x):
            raise ValueError(f"{name}={value!r} must be a whole number in {_range_text(key)}")
        return int(x)
    return x


def _check(scenario: Scenario) -> Scenario:
    """``scenario`` with every value validated and typed; ValueError (one line) naming the key."""
    if not isinstance(scenario.name, str) or not scenario.name:
        raise ValueError(f"disturbance.name={scenario.name!r} must be a non-empty string")
    values = {k: _check_value(k, getattr(scenario, k)) for k in Scenario._fields[1:]}
    for kind in ("do", "uia"):
        low, high = values[f"{kind}_low"], values[f"{kind}_high"]
        if low > high:
            raise ValueError(f"disturbance.{kind}_low={low:g} must be <= disturbance.{kind}_high={high:g} (mg/l)")
        if values[f"{kind}_events"] > 0 and values[f"{kind}_event_days"] < 1:
            raise ValueError(
                f"disturbance.{kind}_event_days={values[f'{kind}_event_days']} must be >= 1 when "
                f"disturbance.{kind}_events={values[f'{kind}_events']:g} > 0"
            )
    return Scenario(name=scenario.name, **values)


def from_config(section: Mapping | None) -> Scenario:
    """The validated scenario of a configuration section (``cfg.disturbance``).

    Keys are the :class:`Scenario` fields (``name`` included); a missing key means no
    disturbance of that kind (0; ``name`` defaults to ``"custom"``), ``None`` is the ``none``
    scenario.

    Raises:
      ValueError: one line naming the key and its allowed range (unknown key, wrong type,
        negative sd, rho >= 1, do_low > do_high, ...).
    """
    if section is None:
        return NONE
    try:
        from omegaconf import DictConfig, OmegaConf

        if isinstance(section, DictConfig):
            section = OmegaConf.to_container(section, resolve=True)
    except ImportError:  # pragma: no cover - omegaconf is a dependency
        pass
    if not isinstance(section, Mapping):
        raise ValueError(f"disturbance={section!r} must be a mapping of {list(Scenario._fields)}")
    unknown = sorted(str(k) for k in set(section) - set(Scenario._fields))
    if unknown:
        raise ValueError(f"unknown disturbance key(s) {unknown}; allowed: {list(Scenario._fields)}")
    values = {k: (0 if k in _INTEGERS else 0.0) for k in Scenario._fields[1:]}
    values.update({k: v for k, v in section.items() if k != "name"})
    name = section.get("name", "custom")
    if not isinstance(name, str):
        name = str(name)
    return _check(Scenario(name=name, **values))


# ----------------------------------------------------------------------------- drawing


def _is_concrete(x: Any) -> bool:
    return not isinstance(x, jax.core.Tracer)


def _on(*values: Any):
    """Whether any of ``values`` is nonzero: a Python bool for concrete values, else a traced bool."""
    if all(_is_concrete(v) for v in values):
        return any(float(v) != 0 for v in values)
    return jnp.any(jnp.stack([jnp.asarray(v, jnp.float32) != 0 for v in values]))


def _pick(on, disturbed, nominal: Array) -> Array:
    """``disturbed()`` where ``on``, else ``nominal``; skipped entirely when ``on`` is a False bool."""
    if on is False:
        return nominal
    value = disturbed()
    if on is True:
        return value
    return jnp.where(on, value, nominal)


def _lognormal(key: Array, s) -> Array:
    """A factor exp(s z - s^2 / 2), z ~ N(0, 1): > 0, mean 1, sd of its log s."""
    s = jnp.asarray(s, jnp.float32)
    return jnp.exp(s * jax.random.normal(key, (), jnp.float32) - 0.5 * s * s)


def _ar1(key: Array, n_days: int, sd, rho) -> Array:
    """(n_days,) stationary AR(1): x_0 ~ N(0, sd^2), x_t = rho x_{t-1} + sqrt(1 - rho^2) sd eps_t."""
    sd = jnp.asarray(sd, jnp.float32)
    rho = jnp.asarray(rho, jnp.float32)
    eps = jax.random.normal(key, (n_days,), jnp.float32)
    x0 = sd * eps[0]
    scale = jnp.sqrt(1.0 - rho * rho) * sd

    def step(x, e):
        x = rho * x + scale * e
        return x, x

    _, rest = jax.lax.scan(step, x0, eps[1:])
    return jnp.concatenate([x0[None], rest])


def _poisson(key: Array, rate) -> Array:
    """A Poisson(rate) count truncated at MAX_EVENTS (the tail mass goes to MAX_EVENTS), by inverse CDF.

    Exact below MAX_EVENTS and cheap to compile (``jax.random.poisson`` is a rejection loop).
    """
    rate = jnp.asarray(rate, jnp.float32)
    ratios = rate / jnp.arange(1, MAX_EVENTS, dtype=jnp.float32)  # pmf_j = pmf_{j-1} * rate / j
    pmf = jnp.exp(-rate) * jnp.concatenate([jnp.ones(1, jnp.float32), jnp.cumprod(ratios)])
    cdf = jnp.cumsum(pmf)  # P(K <= k), k = 0 .. MAX_EVENTS - 1
    u = jax.random.uniform(key, (), jnp.float32)
    return jnp.sum(u >= cdf).astype(jnp.int32)


def _episodes(key: Array, n_days: int, rate, length, low, high) -> tuple[Array, Array]:
    """Episode cover (MAX_EVENTS, n_days) bool and levels (MAX_EVENTS,) of one cage."""
    k_count, k_start, k_level = jax.random.split(key, 3)
    count = _poisson(k_count, rate)
    starts = jax.random.randint(k_start, (MAX_EVENTS,), 0, n_days)
    levels = jax.random.uniform(
        k_level, (MAX_EVENTS,), jnp.float32, jnp.asarray(low, jnp.float32), jnp.asarray(high, jnp.float32)
    )
    active = jnp.arange(MAX_EVENTS) < count
    day = jnp.arange(n_days)[None, :]
    covers = active[:, None] & (day >= starts[:, None]) & (day < starts[:, None] + jnp.asarray(length))
    return covers, levels


def _extend(x: Array, n_days: int) -> Array:
    """``x`` (L,) extended to ``n_days`` with its last value (no-op when already long enough)."""
    if x.shape[-1] >= n_days:
        return x
    return jnp.concatenate([x, jnp.broadcast_to(x[-1], (n_days - x.shape[-1],))])


def _temperature(keys: Mapping[str, Array], s: Scenario, T_nom: Array, Tmin, Tmax) -> Array:
    """(n_days,) degC, one cage's temperature: ``T_nom`` (n_days,) degC + offset + seasonal swing +
    AR(1) noise, clipped into ``[Tmin, Tmax]`` (degC, scalars). ``keys``: the cage's
    ``temperature_offset``, ``seasonal_phase`` and ``temperature_ar1`` keys."""
    n_days = T_nom.shape[-1]
    day = jnp.arange(n_days, dtype=jnp.float32)
    f32 = lambda x: jnp.asarray(x, jnp.float32)  # noqa: E731
    offset = f32(s.temperature_offset_sd) * jax.random.normal(keys["temperature_offset"], (), jnp.float32)
    phase = f32(s.seasonal_phase_day)
    phase = jnp.where(phase < 0, DAYS_PER_YEAR * jax.random.uniform(keys["seasonal_phase"], (), jnp.float32), phase)
    seasonal = f32(s.seasonal_amplitude) * jnp.cos(2 * jnp.pi * (day - phase) / DAYS_PER_YEAR)
    noise = _ar1(keys["temperature_ar1"], n_days, s.temperature_ar1_sd, s.temperature_ar1_rho)
    return jnp.clip(T_nom + offset + seasonal + noise, Tmin, Tmax)


def _oxygen(key: Array, s: Scenario, DO_nom: Array, n_days: int) -> Array:
    """(n_days,) mg/l, one cage's DO: ``min(DO_nom, lowest covering episode level)``, >= 0.

    ``DO_nom`` (n_days,) mg/l; ``key`` the cage's ``oxygen`` key."""
    covers, levels = _episodes(key, n_days, s.do_events, s.do_event_days, s.do_low, s.do_high)
    lowest = jnp.min(jnp.where(covers, levels[:, None], jnp.inf), axis=0)
    return jnp.maximum(jnp.minimum(DO_nom, lowest), 0.0)


def _ammonia(key: Array, s: Scenario, UIA_nom: Array, n_days: int) -> Array:
    """(n_days,) mg/l, one cage's UIA: ``max(UIA_nom, highest covering episode level)``, >= 0.

    ``UIA_nom`` (n_days,) mg/l; ``key`` the cage's ``ammonia`` key."""
    covers, levels = _episodes(key, n_days, s.uia_events, s.uia_event_days, s.uia_low, s.uia_high)
    highest = jnp.max(jnp.where(covers, levels[:, None], -jnp.inf), axis=0)
    return jnp.maximum(jnp.maximum(UIA_nom, highest), 0.0)


def _cage(i: Array, streams: Mapping[str, Array], s: Scenario, on: Mapping[str, Any],
          nominal: Mapping[str, Array], params: env.EnvParams) -> dict[str, Array]:
    """Cage ``i``'s leaves: ``T`` degC, ``DO`` and ``UIA`` mg/l (n_days,), ``h``, ``kmin``, ``w0`` g ().

    ``i`` a uint32 cage index, ``streams`` one key per kind (:data:`_STREAMS`), ``on`` each
    leaf's switch (:func:`_switches`), ``nominal`` the extended (n_days,) forcing; a leaf whose
    kind is off is its nominal value."""
    k = {kind: jax.random.fold_in(stream, i) for kind, stream in streams.items()}
    g = params.growth
    n_days = nominal["T"].shape[-1]
    low, high = growth.model_of(g).temperature_range(g)
    eat, keep = (getattr(g, name) for name in growth.drawn(g))  # consumption and maintenance coefficients
    return {
        "T": _pick(on["T"], lambda: _temperature(k, s, nominal["T"], low, high), nominal["T"]),
        "DO": _pick(on["DO"], lambda: _oxygen(k["oxygen"], s, nominal["DO"], n_days), nominal["DO"]),
        "UIA": _pick(on["UIA"], lambda: _ammonia(k["ammonia"], s, nominal["UIA"], n_days), nominal["UIA"]),
        "h": _pick(on["h"], lambda: eat * _lognormal(k["h"], s.h_rel_sd), eat),
        "kmin": _pick(on["kmin"], lambda: keep * _lognormal(k["kmin"], s.kmin_rel_sd), keep),
        "w0": _pick(
            on["w0"],
            lambda: jnp.maximum(params.w_ref[0] * _lognormal(k["stocking"], s.stocking_rel_sd), g.w_floor),
            params.w0,
        ),
    }


def _check_draw(params: env.EnvParams, n: int, system: str) -> int:
    """``n`` as an int, after checking ``system``, ``n`` >= 1 and unbatched ``params``; ValueError otherwise."""
    if system not in env.SYSTEMS:
        raise ValueError(f"unknown system {system!r}; allowed: {list(env.SYSTEMS)}")
    if not (isinstance(n, (int, np.integer)) and not isinstance(n, bool) and n >= 1):
        raise ValueError(f"number of disturbed copies n={n!r} must be a whole number >= 1")
    if jnp.ndim(params.w0) != 0 or jnp.ndim(params.forcing.T) != 1 or jnp.ndim(params.w_ref) != 1:
        raise ValueError(
            "disturbance.draw needs one run's unbatched params (scalar w0, 1-D forcing and w_ref); "
            f"got w0 {jnp.shape(params.w0)}, forcing.T {jnp.shape(params.forcing.T)}"
        )
    return int(n)


def _switches(s: Scenario, system: str) -> dict[str, Any]:
    """Each disturbed leaf's switch (:func:`_on`: False, True or a traced bool); tanks never touch ``T``."""
    temp_on = False if system == "tank" else _on(s.temperature_offset_sd, s.temperature_ar1_sd, s.seasonal_amplitude)
    return {"T": temp_on, "DO": _on(s.do_events), "UIA": _on(s.uia_events),
            "h": _on(s.h_rel_sd), "kmin": _on(s.kmin_rel_sd), "w0": _on(s.stocking_rel_sd)}


def draw(key: Array, params: env.EnvParams, scenario: Scenario, n: int, system: str) -> env.EnvParams:
    """``n`` disturbed copies of ``params`` under ``scenario`` (see the module docstring).

    Args:
      key: a PRNG key; the same key gives identical copies.
      params: one run's environment parameters (unbatched: scalar growth leaves and ``w0``,
        1-D forcing and reference).
      scenario: the disturbance (:func:`from_config`); static under jit, or numbers.
      n: number of copies (static).
      system: "cage" or "tank" (static); tanks ignore the temperature fields.

    Returns:
      EnvParams whose every leaf has a leading axis ``n``; ``w_ref`` and every leaf no active
      kind touches are the nominal values broadcast.

    Raises:
      ValueError: unknown system, n < 1, batched params or (for a concrete scenario) an invalid value.
    """
    n = _check_draw(params, n, system)
    if all(_is_concrete(x) for x in scenario[1:]):
        scenario = _check(scenario)
    on = _switches(scenario, system)
    forcing_touched = any(on[name] is not False for name in ("T", "DO", "UIA"))
    n_days = params.forcing.T.shape[-1]
    if forcing_touched:
        n_days = max(n_days, params.w_ref.shape[-1])
    nominal = {name: _extend(getattr(params.forcing, name), n_days) for name in ("T", "DO", "UIA")}
    streams = {kind: jax.random.fold_in(key, number) for kind, number in _STREAMS.items()}

    out = env.repeated(params, n)
    if all(x is False for x in on.values()):
        return out  # nothing active: the nominal values, bit for bit
    drawn = jax.vmap(lambda i: _cage(i, streams, scenario, on, nominal, params))(jnp.arange(n, dtype=jnp.uint32))

    def take(name, nominal_n):
        return nominal_n if on[name] is False else drawn[name]

    forcing = out.forcing
    if forcing_touched:
        forcing = forcing._replace(**{name: take(name, env.repeated(nominal[name], n)) for name in ("T", "DO", "UIA")})
    eat, keep = growth.drawn(out.growth)
    coefficients = out.growth._replace(**{eat: take("h", getattr(out.growth, eat)),
                                          keep: take("kmin", getattr(out.growth, keep))})
    return out._replace(forcing=forcing, growth=coefficients, w0=take("w0", out.w0))
