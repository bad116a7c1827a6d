"""Calibration of the growth model to a farm's records (``aquajax-calibrate``'s library).

The model starts at the first weighing's mean weight and is stepped daily (the env's Euler step,
one day) through the records' rations and water; each ration becomes the feeding level the model
defines, ``f = feed_g / (ration_max * w)`` on the model's own weight ``w``, capped at 1 (fish eat
at most the maximal ration). The listed coefficients (default ``h`` and ``kmin``) are fitted on a
log scale, within ``bounds`` times their preset value either way (a temperature within just under
half the narrowest gap of its chain, so that ``Tmin < Topt < Tmax``, ``T_low < CTO < CTM`` and
``RTO < RTM`` hold: :func:`temperature_reach`), by optax's L-BFGS (or
Adam), through the jitted model, to the weighings after the first (of every cage, for records of
several cages: shared coefficients, each cage from its own first weighing):

    residual_i = (log w_model(day_i) - log weight_i) / s_i,   s_i = se_i / weight_i

``s_i`` is the weighing's relative standard error (``weight_sd / sqrt(n_weighed)``) where the
records give it, else 1 with the residual variance estimated from the fit (``SSR / (n - p)``).
Standard errors come from the Gauss-Newton Hessian ``J^T J`` at the optimum (log scale: a
coefficient's 95 % interval is ``exp(log c +- 1.96 se)``). A coefficient is reported as not
identifiable (``value`` null, the reason given, the fitted number kept as ``used``) when the
Hessian has a flat direction (eigenvalue ratio under :data:`FLAT_RATIO`) that it loads on, when
its correlation with another fitted coefficient reaches :data:`CORRELATED`, when the fit ends at
its bound, or when its log-scale standard error exceeds :data:`LOOSE_SE`.

Outputs in ``out``: ``calibration.json`` (values, standard errors, intervals, correlations,
residuals per weighing, RMSE) and ``fit.png`` (records, fitted and preset trajectories). Every
command takes the calibrated model as ``growth.calibration=OUT/calibration.json`` (with the same
``growth.preset``; ``growth.overrides`` still apply on top).
"""

from __future__ import annotations

import functools
import math
from pathlib import Path
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
import optax

from aquajax.farm import records
from aquajax.ranges import above, at_least
from aquajax.sim import forcing, growth

FITTABLE = growth.all_fittable()  # of every model; a preset's model allows its own (growth.MODELS[...].FITTABLE)
METHODS = ("lbfgs", "adam")
FLAT_RATIO = 1e-8  # smallest / largest eigenvalue of J^T J below which a direction counts as flat
CORRELATED = 0.99  # |correlation| from which two fitted coefficients are not separately identifiable
LOOSE_SE = 1.0  # log-scale standard error above which (a 95 % interval over a factor 50) a value is not identified
Z95 = 1.959964  # two-sided 95 % normal quantile
# The fit has converged once the loss (float32) has not fallen by STALL_RELATIVE of itself for
# STALL_STEPS iterations: its gradient does not reach a tolerance near zero at float32 precision.
STALL_RELATIVE, STALL_STEPS = 1e-6, 20


class Options(NamedTuple):
    """How to fit (the command's settings)."""

    fit: tuple[str, ...] | None = None  # None: the model's CALIBRATED (Yang: h, kmin; bioenergetics: ED_food, RA)
    preset: str = "thailand"
    method: str = "lbfgs"
    steps: int = 300  # optimiser iterations at most
    bounds: float = 10.0  # each coefficient within [preset / bounds, preset * bounds]
    learning_rate: float = 0.05  # Adam's, on the log scale
    temperature: float = forcing.DEFAULT_TEMPERATURE  # degC, where the records give none
    DO: float = forcing.DEFAULT_DO  # mg/l, where the records give none
    UIA: float = forcing.DEFAULT_UIA  # mg/l, where the records give none
    max_gap: int = records.MAX_GAP_DAYS  # days between two rows at most
    holdout: tuple[str, ...] = ()  # cages of the records left out of the fit and predicted by it


# The numbers of Options and the values each may take, written once (aquajax-calibrate's settings read them).
OPTION_RULES = {"steps": at_least(1), "bounds": above(1, " (a factor either side of the preset)"),
                "learning_rate": above(0), "max_gap": at_least(1, " days")}


def fitted_names(options: Options) -> tuple[str, ...]:
    """The coefficients ``options`` fit: ``options.fit``, else the preset's model's ``CALIBRATED``
    (Yang: h, kmin; bioenergetics: ED_food, RA)."""
    if options.fit is not None:
        return tuple(options.fit)
    return growth.MODELS[growth.PRESET_MODELS[options.preset]].CALIBRATED


def check(options: Options) -> None:
    """Raise ValueError (one line, naming the setting) on settings the fit cannot use."""
    if options.preset not in growth.PRESETS:
        raise ValueError(f"growth={options.preset!r} is unknown; allowed: {sorted(growth.PRESETS)}")
    model = growth.MODELS[growth.PRESET_MODELS[options.preset]]
    fit = fitted_names(options)
    bad = [name for name in fit if name not in model.FITTABLE]
    if not fit or bad:
        raise ValueError(f"fit={list(fit)}: fit at least one of {list(model.FITTABLE)} (growth={options.preset}, "
                         f"model {model.NAME})")
    if len(set(fit)) != len(fit):
        raise ValueError(f"fit={list(fit)} names a coefficient twice")
    if options.method not in METHODS:
        raise ValueError(f"method={options.method!r} is unknown; allowed: {list(METHODS)}")
    for name, rule in OPTION_RULES.items():
        value = getattr(options, name)
        if not rule.ok(value):
            raise ValueError(f"{name}={value!r} is out of range; allowed: {rule.allowed}")
    for name, value in (("temperature", options.temperature), ("DO", options.DO), ("UIA", options.UIA)):
        forcing.check_physical(name, value, "the setting for days the records give none")


class Data(NamedTuple):
    """The records as the jitted model reads them (D days, K weighings after the first)."""

    feed_g: jax.Array  # (D - 1,), g per fish each day before the last
    T: jax.Array  # (D - 1,), degC
    DO: jax.Array  # (D - 1,), mg/l
    UIA: jax.Array  # (D - 1,), mg/l
    w0: jax.Array  # (), g, the first weighing
    at: jax.Array  # (K,), int, the weighings' day indices
    log_weight: jax.Array  # (K,), log g
    scale: jax.Array  # (K,), the residuals' divisors s_i


def data_of(rec: records.Records, options: Options, padded_to: tuple[int, int] | None = None) -> Data:
    """The model's inputs from the records; mixed weighings (some with a standard error, some
    without) are an error. ``padded_to`` (days, weighings): arrays that long, the days after the
    records' last fed nothing in its water and the weighings after theirs left out of the fit
    (an infinite divisor), so records of different lengths share one compiled program."""
    days = len(rec.day)
    water = {name: rec.water.get(name, np.full(days, default)) for name, default in
             (("temperature", options.temperature), ("DO", options.DO), ("UIA", options.UIA))}
    at = np.flatnonzero(rec.weighed)[1:]
    se = rec.weight_se[at]
    if np.isnan(se).any() and not np.isnan(se).all():
        day = rec.day[at[np.isnan(se)][0]]
        raise ValueError(f"records {rec.path!r} day {day}: a weighing without n_weighed and weight_sd among "
                         f"weighings with them; give them for every weighing or none")
    scale = np.ones(len(at)) if np.isnan(se).all() else se / rec.weight[at]
    days_to, weighings_to = (days, len(at)) if padded_to is None else padded_to
    if days_to < days or weighings_to < len(at):
        raise ValueError(f"padded_to={padded_to} is shorter than the records ({days} days, {len(at)} weighings)")

    def padded(x, n, fill):
        return jnp.asarray(np.concatenate([x, np.full(n - len(x), fill)]), jnp.float32)

    def daily(x):
        return padded(x[:-1], days_to - 1, x[-2] if len(x) > 1 else 0.0)

    return Data(feed_g=padded(rec.feed_g[:-1], days_to - 1, 0.0), T=daily(water["temperature"]), DO=daily(water["DO"]),
                UIA=daily(water["UIA"]), w0=jnp.float32(rec.weight[rec.weighed][0]),
                at=jnp.asarray(np.concatenate([at, np.zeros(weighings_to - len(at), int)])),
                log_weight=padded(np.log(rec.weight[at]), weighings_to, 0.0),
                scale=padded(scale, weighings_to, np.inf))


def with_coefficients(base: growth.GrowthParams, names: tuple[str, ...], log_values: jax.Array):
    """``base`` with coefficients ``names`` set to ``exp(log_values)``."""
    return base._replace(**{name: jnp.exp(log_values[i]) for i, name in enumerate(names)})


@jax.jit
def trajectory(params: growth.GrowthParams, data: Data) -> jax.Array:
    """The model's weight (D,) g on every day of the records, from the first weighing."""
    def day(w, x):
        feed, T, DO, UIA = x
        f = jnp.clip(feed / (growth.max_ration(w, params) * w), 0.0, 1.0)
        return growth.integrate(w, f, T, DO, UIA, params, days=1.0), w

    last, before = jax.lax.scan(day, data.w0, (data.feed_g, data.T, data.DO, data.UIA))
    return jnp.append(before, last)


@jax.jit
def fed_at_levels(params: growth.GrowthParams, data: Data, levels: jax.Array) -> jax.Array:
    """The model's weight (D,) g from ``data.w0`` fed at feeding level ``levels[d]`` (D,) on day d
    (in the records' water; their rations are not read)."""
    def day(w, x):
        f, T, DO, UIA = x
        return growth.integrate(w, f, T, DO, UIA, params, days=1.0), w

    last, before = jax.lax.scan(day, data.w0, (levels[:-1], data.T, data.DO, data.UIA))
    return jnp.append(before, last)


@functools.partial(jax.jit, static_argnums=1)
def residuals(log_values: jax.Array, names: tuple[str, ...], base: growth.GrowthParams, data: Data) -> jax.Array:
    """(K,) scaled log residuals of the weighings after the first; (C * K,) for the ``data`` of C
    cages stacked (leaves with a leading cage axis, :func:`stacked`), cage after cage."""
    params = with_coefficients(base, names, log_values)
    if jnp.ndim(data.w0) == 0:
        w = trajectory(params, data)
        return (jnp.log(w[data.at]) - data.log_weight) / data.scale
    w = jax.vmap(trajectory, in_axes=(None, 0))(params, data)
    return ((jnp.log(jnp.take_along_axis(w, data.at, axis=1)) - data.log_weight) / data.scale).reshape(-1)


def stacked(cages: list[records.Records], options: Options) -> tuple[Data, list[Data]]:
    """The model's inputs of several cages, each padded to the longest (:func:`data_of`), stacked
    on a leading cage axis; and each cage's own."""
    longest = (max(len(r.day) for r in cages), max(int(r.weighed.sum()) - 1 for r in cages))
    each = [data_of(r, options, longest) for r in cages]
    return jax.tree_util.tree_map(lambda *x: jnp.stack(x), *each), [data_of(r, options) for r in cages]


class Fit(NamedTuple):
    log_values: np.ndarray  # (p,) fitted log coefficients
    loss: float  # 0.5 * sum of squared residuals
    iterations: int
    converged: bool  # the loss stalled (STALL_STEPS) within the iteration limit


def fit(names: tuple[str, ...], base: growth.GrowthParams, data: Data, options: Options) -> Fit:
    """Minimise 0.5 * |residuals|^2 over the log coefficients within the bounds (a tanh maps an
    unbounded variable onto them; it starts at the preset values), in one compiled loop; the best
    iterate, and whether the loss stalled (:data:`STALL_STEPS`) before ``options.steps``."""
    log_values, iterations, converged, value = _solve(names, base, data, options)
    return Fit(log_values=np.asarray(log_values), loss=float(value), iterations=int(iterations),
               converged=bool(converged))


def temperature_reach(base: growth.GrowthParams, name: str):
    """How far (degC) the temperature ``name`` may move from ``base`` in a fit: just under half the
    narrowest gap of its chain in the model's ``TEMPERATURE_ORDER`` (Tmin, Topt, Tmax; T_low, CTO,
    CTM; RTO, RTM), so the chain's order always holds (0 for a coefficient that is no temperature)."""
    if name not in growth.fitted_temperatures(base):
        return jnp.float32(0.0)
    (chain,) = [c for c in growth.model_of(base).TEMPERATURE_ORDER if name in c]
    values = [jnp.float32(getattr(base, n)) for n in chain]
    return 0.4999 * functools.reduce(jnp.minimum, [b - a for a, b in zip(values, values[1:], strict=False)])


def bounded(names: tuple[str, ...], base: growth.GrowthParams, bounds: float):
    """``u -> log coefficients``: each coefficient within ``bounds`` times its ``base`` value either
    way (a tanh of the unbounded ``u``, 0 at ``base``), a temperature within
    :func:`temperature_reach` of its value instead."""
    values = jnp.stack([jnp.float32(getattr(base, n)) for n in names])
    is_temperature = jnp.asarray([n in growth.fitted_temperatures(base) for n in names])
    reach = jnp.stack([temperature_reach(base, n) for n in names])
    scale = jnp.float32(math.log(bounds))

    def to_log(u):
        return jnp.where(is_temperature, jnp.log(values + reach * jnp.tanh(u)), jnp.log(values) + scale * jnp.tanh(u))

    return to_log


def at_bound(name: str, log_value: float, base: growth.GrowthParams, bounds: float) -> bool:
    """Whether a fitted coefficient ends at its bound (:func:`bounded`)."""
    if name in growth.fitted_temperatures(base):
        return abs(math.exp(log_value) - float(getattr(base, name))) > 0.999 * float(temperature_reach(base, name))
    return abs(log_value - math.log(getattr(base, name))) > math.log(bounds) * 0.999


@functools.partial(jax.jit, static_argnums=(0, 3))
def _solve(names: tuple[str, ...], base: growth.GrowthParams, data: Data, options: Options):
    start = jnp.log(jnp.stack([jnp.float32(getattr(base, n)) for n in names]))
    to_log = bounded(names, base, options.bounds)
    loss = lambda u: 0.5 * jnp.sum(residuals(to_log(u), names, base, data) ** 2)  # noqa: E731
    if options.method == "lbfgs":
        solver, value_and_grad = optax.lbfgs(), optax.value_and_grad_from_state(loss)
    else:
        solver, value_and_grad = optax.adam(options.learning_rate), jax.value_and_grad(loss)

    def step(carry):
        u, state, i, best_u, best, since = carry
        if options.method == "lbfgs":
            value, grad = value_and_grad(u, state=state)
            updates, state = solver.update(grad, state, u, value=value, grad=grad, value_fn=loss)
        else:
            value, grad = value_and_grad(u)
            updates, state = solver.update(grad, state, u)
        better = value < best * (1.0 - STALL_RELATIVE)
        best_u, best = jnp.where(value < best, u, best_u), jnp.minimum(value, best)
        return optax.apply_updates(u, updates), state, i + 1, best_u, best, jnp.where(better, 0, since + 1)

    u = jnp.zeros_like(start)
    carry = (u, solver.init(u), jnp.int32(0), u, jnp.float32(jnp.inf), jnp.int32(0))
    carry = jax.lax.while_loop(lambda c: (c[2] < options.steps) & (c[5] < STALL_STEPS), step, carry)
    _, _, i, best_u, best, since = carry
    return to_log(best_u), i, since >= STALL_STEPS, best


def uncertainty(names, base, data, log_values, known_scale: bool) -> dict:
    """Standard errors (log scale), correlation and identifiability from the Gauss-Newton Hessian."""
    jac = np.asarray(jax.jacfwd(residuals)(jnp.asarray(log_values), names, base, data), float)
    r = np.asarray(residuals(jnp.asarray(log_values), names, base, data), float)
    counted = np.isfinite(np.asarray(data.scale)).reshape(-1)  # padding (padded_to) is no residual
    jac, r = jac[counted], r[counted]
    n, p = jac.shape
    hessian = jac.T @ jac
    eigenvalues, vectors = np.linalg.eigh(hessian)
    top = max(float(eigenvalues[-1]), 1e-300)
    flat = [i for i in range(p) if eigenvalues[i] / top < FLAT_RATIO]
    def flat_reason(k: int, i: int) -> str:
        partners = [names[j] for j in range(p) if j != k and abs(vectors[j, i]) > 0.1]
        if not partners:
            return "a flat direction of the fit: the records do not change with it"
        return f"a flat direction of the fit: the records cannot tell it apart from {', '.join(partners)}"

    unidentified = {names[k]: flat_reason(k, i) for i in flat for k in range(p) if abs(vectors[k, i]) > 0.1}
    dof = n - (p - len(flat))  # the residuals less the directions the records fix
    variance = 1.0 if known_scale else (float(r @ r) / dof if dof > 0 else math.nan)
    if not math.isfinite(variance):
        return {"se": [math.nan] * p, "correlation": None, "unidentified": unidentified, "dof": dof,
                "variance": variance}
    # The pseudo-inverse leaves the flat directions out: the coefficients off them keep their errors.
    inverse = np.where(eigenvalues / top < FLAT_RATIO, 0.0, 1.0 / np.maximum(eigenvalues, 1e-300))
    covariance = variance * (vectors * inverse) @ vectors.T
    se = np.sqrt(np.maximum(np.diag(covariance), 0.0))
    with np.errstate(invalid="ignore", divide="ignore"):
        correlation = covariance / np.outer(se, se)
    for a in range(p):
        for b in range(p):
            if a != b and abs(correlation[a, b]) >= CORRELATED and names[a] not in unidentified:
                unidentified[names[a]] = (f"correlation {correlation[a, b]:+.3f} with {names[b]}: the records fix "
                                          f"a combination of the two, not each")
    correlation = np.where(np.isfinite(correlation), correlation, np.nan)
    return {"se": se.tolist(), "correlation": [[None if np.isnan(x) else float(x) for x in row] for row in correlation],
            "unidentified": unidentified, "dof": dof, "variance": variance}


def _assessed(names, base, data, options: Options, known_scale: bool):
    """(fit, uncertainty, name -> (reason it is not identified, or None; whether at its bound))."""
    result = fit(names, base, data, options)
    spread = uncertainty(names, base, data, result.log_values, known_scale)
    verdicts = {}
    for i, name in enumerate(names):
        se, reason = spread["se"][i], spread["unidentified"].get(name)
        ends_at_bound = at_bound(name, float(result.log_values[i]), base, options.bounds)
        if reason is None and not math.isfinite(se):
            reason = "no residual degrees of freedom to estimate the error from (give n_weighed and weight_sd)"
        elif reason is None and ends_at_bound:
            reach = float(temperature_reach(base, name))
            where = f"preset +- {reach:.3g} C" if reach else f"preset x or / bounds={options.bounds:g}"
            reason = f"the fit ends at its bound ({where}): the records do not hold it"
        elif reason is None and se > LOOSE_SE:
            reason = (f"its 95 % interval spans a factor {math.exp(2 * Z95 * se):.3g}: the records barely "
                      f"constrain it")
        verdicts[name] = (reason, ends_at_bound)
    return result, spread, verdicts


def _at_preset(base: growth.GrowthParams, data: Data, tried: Fit) -> Fit:
    """The Fit of no coefficient (every one held at its preset value): the preset's loss, the
    iterations and convergence of the fit ``tried`` before."""
    loss = 0.5 * float(jnp.sum(residuals(jnp.zeros((0,), jnp.float32), (), base, data) ** 2))
    return Fit(log_values=np.zeros(0), loss=loss, iterations=tried.iterations, converged=tried.converged)


def check_water(rec: records.Records, data: Data, base: growth.GrowthParams, options: Options) -> None:
    """ValueError (one line) where the records' water leaves the model's valid temperatures
    [Tmin, Tmax] of ``base``: there its temperature factor is near 0 (7e-55 at 25 C under
    ``thailand``), so the model cannot grow the fish and the fit cannot move. The error names the
    first day, the range, and the presets whose range covers the records' water."""
    T = np.asarray(data.T, float)[: max(len(rec.day) - 1, 1)]
    low, high = growth.temperature_range(base)
    bad = (T < np.float32(low)) | (T > np.float32(high))
    if not bad.any():
        return
    i = int(np.argmax(bad))
    where = (f"records {rec.path!r} day {int(rec.day[i])}" if "temperature" in rec.water
             else f"temperature={options.temperature:g} (the setting: the records give none)")
    ranges = {name: growth.temperature_range(growth.preset(name)) for name in growth.PRESETS}
    covering = [name for name, (lo, hi) in ranges.items() if lo <= T.min() and T.max() <= hi]
    hint = (f"presets whose range covers the water ({T.min():.4g}-{T.max():.4g} C): growth={', growth='.join(covering)}"
            if covering else f"no preset's range covers the water ({T.min():.4g}-{T.max():.4g} C)")
    raise ValueError(f"{where}: {T[i]:.4g} C lies outside growth={options.preset}'s valid temperatures "
                     f"{growth.temperature_range_text(base)} on {int(bad.sum())} of {len(T)} days; there the model "
                     f"cannot grow the fish and the fit cannot move; {hint}")


def check_movable(names: tuple[str, ...], base: growth.GrowthParams, data: Data, options: Options) -> None:
    """ValueError (one line) where the fit's loss does not change with any fitted coefficient at
    the start (no gradient: e.g. no feed and no weight change, DO at or below DOmin every day)."""
    to_log = bounded(names, base, options.bounds)
    grad = jax.grad(lambda u: 0.5 * jnp.sum(residuals(to_log(u), names, base, data) ** 2))(jnp.zeros(len(names)))
    grad = np.asarray(grad, float)
    if not np.all(np.isfinite(grad)):
        raise ValueError(f"fit={list(names)}: the fit's loss is not finite at growth={options.preset}'s values "
                         f"(check the records' water and rations)")
    if np.all(np.abs(grad) < 1e-12):
        raise ValueError(f"fit={list(names)}: the records do not change with any of them at growth={options.preset}'s "
                         f"values (no gradient): the fit cannot move; check the rations and the water")


def _cages(path, options: Options) -> tuple[list[records.Records], list[records.Records]]:
    """(the cages fitted, the cages held out) of ``path`` (a file, or loaded Records of one cage)."""
    found = {path.cage: path} if isinstance(path, records.Records) else records.load_cages(path, options.max_gap)
    unknown = [c for c in options.holdout if c not in found]
    if unknown:
        raise ValueError(f"holdout={','.join(unknown)}: no such cage in the records; cages: "
                         f"{', '.join(found) or '(none)'}")
    fitted = [r for c, r in found.items() if c not in options.holdout]
    if not fitted:
        raise ValueError(f"holdout={','.join(options.holdout)} holds out every cage; leave one to fit")
    known = {not np.isnan(r.weight_se[np.flatnonzero(r.weighed)[1:]]).all() for r in fitted}
    if len(known) > 1:
        raise ValueError("some cages' weighings give n_weighed and weight_sd and others do not; give them for "
                         "every cage or none")
    return fitted, [found[c] for c in options.holdout]


def _report(rec: records.Records, data: Data, fitted: growth.GrowthParams, base: growth.GrowthParams) -> dict:
    """One cage's weighings against the fitted and the preset model, its RMSE and trajectories."""
    model = np.asarray(trajectory(fitted, data), float)[: len(rec.day)]
    preset_model = np.asarray(trajectory(base, data), float)[: len(rec.day)]
    weighed = np.flatnonzero(rec.weighed)
    se_g = [None if np.isnan(x) else float(x) for x in rec.weight_se]
    rows = [{"cage": rec.cage, "day": int(rec.day[i]), "observed_g": float(rec.weight[i]),
             "fitted_g": float(model[i]), "preset_g": float(preset_model[i]), "se_g": se_g[i],
             "residual_g": float(model[i] - rec.weight[i])} for i in weighed]
    errors = np.array([row["residual_g"] for row in rows[1:]])
    preset_errors = np.array([row["preset_g"] - row["observed_g"] for row in rows[1:]])
    log_errors = np.log(model[weighed[1:]]) - np.log(rec.weight[weighed[1:]])
    final = float(rec.weight[weighed[-1]])
    rmse = float(np.sqrt(np.mean(errors ** 2)))
    return {"cage": rec.cage, "weighings": rows, "rmse_g": rmse, "rmse_pct_of_final": 100 * rmse / final,
            "preset_rmse_g": float(np.sqrt(np.mean(preset_errors ** 2))), "final_g": final,
            "log_errors": log_errors, "days": [int(rec.day[0]), int(rec.day[-1])],
            "trajectory": {"day": rec.day.tolist(), "fitted_g": model.tolist(), "preset_g": preset_model.tolist()}}


def _refit_without_held(options: Options, base, data: Data, known_scale: bool, result, spread, verdicts):
    """(names fitted, fit, uncertainty, verdicts) after holding each coefficient the records barely
    constrain or push to a bound at its preset value and fitting the others (if any) again."""
    held = tuple(n for n, (reason, bound) in verdicts.items()
                 if reason and (bound or reason.startswith("its 95 % interval")))
    if not held:
        return options.fit, result, spread, verdicts
    names = tuple(n for n in options.fit if n not in held)
    first = verdicts
    if names:
        result, spread, verdicts = _assessed(names, base, data, options, known_scale)
    else:
        n_residuals = int(np.isfinite(np.asarray(data.scale)).sum())  # of every cage
        result, spread, verdicts = _at_preset(base, data, result), {"se": [], "correlation": [],
                                                                    "dof": n_residuals}, {}
    rest = "the others fitted without it" if names else "nothing else to fit"
    verdicts.update({n: (f"{first[n][0]}; held at its preset value, {rest}", first[n][1]) for n in held})
    return names, result, spread, verdicts


def _coefficient_table(fit: tuple[str, ...], names: tuple[str, ...], fitted, base, spread: dict,
                       verdicts: dict) -> dict:
    """calibration.json's ``coefficients``: per coefficient of ``fit`` its value, the value used,
    the preset's, standard error and 95 % interval (None where not identifiable), and why."""
    coefficients = {}
    for name in fit:
        reason, at_bound = verdicts[name]
        i = names.index(name) if name in names else None
        value = float(getattr(fitted, name))
        se = spread["se"][i] if i is not None else math.nan
        coefficients[name] = {
            "value": None if reason else value, "used": value, "preset": float(getattr(base, name)),
            "se": None if reason else value * se,
            "ci95": None if reason else [value * math.exp(-Z95 * se), value * math.exp(Z95 * se)],
            "identifiable": reason is None, "reason": reason, "at_bound": bool(at_bound)}
    return coefficients


def calibrate(path: str | Path | records.Records, options: Options | None = None,
              base: growth.GrowthParams | None = None, padded_to: tuple[int, int] | None = None) -> dict:
    """Fit the model to the records at ``path`` (or loaded :class:`~aquajax.farm.records.Records`),
    starting from ``base`` (default: the preset ``options.preset``; ``options`` default:
    :class:`Options`()); the content of ``calibration.json``. ``padded_to``: see :func:`data_of`
    (one cage).

    Records of several cages (a ``cage`` column) are fitted together, with shared coefficients,
    each cage from its own first weighing through its own rations and water; the cages of
    ``options.holdout`` are left out of the fit and predicted by it (``holdout``: each one's RMSE
    in g and in % of its final weight, beside the preset's).

    A coefficient the records barely constrain or push to a bound is held at its preset value and
    the others are fitted again without it (``used`` is then the preset's); coefficients the
    records fix only together (a flat direction, a correlation near 1) keep their joint fit, which
    reproduces the records."""
    options = Options() if options is None else options
    check(options)
    options = options._replace(fit=fitted_names(options))
    cages, held_out = _cages(path, options)
    base = growth.preset(options.preset) if base is None else base
    if len(cages) == 1:
        data, each = data_of(cages[0], options, padded_to), [data_of(cages[0], options)]
    elif padded_to is not None:
        raise ValueError("padded_to is for the records of one cage")
    else:
        data, each = stacked(cages, options)
    for rec, own in zip(cages, each, strict=True):
        check_water(rec, own, base, options)
    check_movable(options.fit, base, data, options)
    rec = cages[0]
    known_scale = not np.isnan(rec.weight_se[np.flatnonzero(rec.weighed)[1:]]).all()
    result, spread, verdicts = _assessed(options.fit, base, data, options, known_scale)
    names, result, spread, verdicts = _refit_without_held(options, base, data, known_scale, result, spread, verdicts)
    fitted = with_coefficients(base, names, jnp.asarray(result.log_values))
    coefficients = _coefficient_table(options.fit, names, fitted, base, spread, verdicts)
    reports = [_report(r, own, fitted, base) for r, own in zip(cages, each, strict=True)]
    errors = np.array([row["residual_g"] for rep in reports for row in rep["weighings"][1:]])
    log_errors = np.concatenate([rep.pop("log_errors") for rep in reports])
    holdout = {}
    for r in held_out:
        rep = _report(r, data_of(r, options), fitted, base)
        rep.pop("log_errors")
        holdout[r.cage] = rep
    return {"records": rec.path, "preset": options.preset, "fit": list(options.fit), "fitted_jointly": list(names),
            "method": options.method, "bounds": options.bounds, "coefficients": coefficients,
            "correlation": {"names": list(names), "matrix": spread["correlation"]},
            "weighings": [row for rep in reports for row in rep["weighings"]],
            "rmse_g": float(np.sqrt(np.mean(errors ** 2))), "rmse_log": float(np.sqrt(np.mean(log_errors ** 2))),
            "dof": spread["dof"], "loss": result.loss, "iterations": result.iterations,
            "converged": result.converged, "days": reports[0]["days"], "trajectory": reports[0]["trajectory"],
            "cages": reports, "holdout": holdout}


def figure(result: dict, out: Path) -> None:
    """``fit.png``: each cage's weighings (with their 95 % error bars where known), its fitted and
    preset model; the held-out cages' weighings and predictions dashed."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4))
    fitted = ", ".join(f"{k} {v['used']:.4g}" for k, v in result["coefficients"].items())
    shown = [(rep, False) for rep in result["cages"]] + [(rep, True) for rep in result["holdout"].values()]
    for k, (rep, held_out) in enumerate(shown):
        t, rows, colour = rep["trajectory"], rep["weighings"], f"C{k % 10}"
        name = f"cage {rep['cage']}: " if rep["cage"] else ""
        ax.plot(t["day"], t["preset_g"], color="0.6", ls=":", lw=1.0,
                label=f"preset {result['preset']}" if k == 0 else None)
        ax.plot(t["day"], t["fitted_g"], color=colour, ls="--" if held_out else "-", lw=1.5,
                label=(f"{name}held out, predicted (RMSE {rep['rmse_g']:.2f} g)" if held_out
                       else f"{name}calibrated ({fitted})" if k == 0 else f"{name}calibrated"))
        se = [Z95 * (r["se_g"] or 0.0) for r in rows]
        ax.errorbar([r["day"] for r in rows], [r["observed_g"] for r in rows], yerr=se, fmt="o", color=colour,
                    mfc="none" if held_out else colour, ms=3, lw=1, label="weighings" if k == 0 else None)
    ax.set_xlabel("day")
    ax.set_ylabel("mean weight (g)")
    ax.set_title(f"calibration to {Path(result['records']).name}: RMSE {result['rmse_g']:.2f} g", fontsize=10)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out / "fit.png", dpi=120)
    plt.close(fig)
