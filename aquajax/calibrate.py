"""Calibration of the growth model to a farm's records: ``aquajax-calibrate RECORDS.csv``.

    aquajax-calibrate docs/examples/farm_records.csv fit=[h,kmin] growth=thailand out=calibration

The model starts at the first weighing's mean weight and is stepped daily (the env's Euler step,
one day) through the records' rations and water; each ration becomes the feeding level the model
defines, ``f = feed_g / (ration_max * w)`` on the model's own weight ``w``, capped at 1 (fish eat
at most the maximal ration). The listed coefficients (default ``h`` and ``kmin``) are fitted on a
log scale, within ``bounds`` times their preset value either way, by optax's L-BFGS (or Adam),
through the jitted model, to the weighings after the first:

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

import argparse
import functools
import json
import math
import sys
from pathlib import Path
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
import optax

from aquajax import forcing, growth, records, settings

FITTABLE = ("h", "kmin", "m", "n", "b", "a", "rho", "j", "kappa", "Topt", "Tmin", "Tmax")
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

    fit: tuple[str, ...] = ("h", "kmin")
    preset: str = "thailand"
    method: str = "lbfgs"
    steps: int = 300  # optimiser iterations at most
    bounds: float = 10.0  # each coefficient within [preset / bounds, preset * bounds]
    learning_rate: float = 0.05  # Adam's, on the log scale
    temperature: float = forcing.DEFAULT_TEMPERATURE  # degC, where the records give none
    DO: float = forcing.DEFAULT_DO  # mg/l, where the records give none
    UIA: float = forcing.DEFAULT_UIA  # mg/l, where the records give none
    max_gap: int = records.MAX_GAP_DAYS  # days between two rows at most


def check(options: Options) -> None:
    """Raise ValueError (one line, naming the setting) on settings the fit cannot use."""
    bad = [name for name in options.fit if name not in FITTABLE]
    if not options.fit or bad:
        raise ValueError(f"fit={list(options.fit)}: fit at least one of {list(FITTABLE)}")
    if len(set(options.fit)) != len(options.fit):
        raise ValueError(f"fit={list(options.fit)} names a coefficient twice")
    if options.preset not in growth.PRESETS:
        raise ValueError(f"growth={options.preset!r} is unknown; allowed: {sorted(growth.PRESETS)}")
    if options.method not in METHODS:
        raise ValueError(f"method={options.method!r} is unknown; allowed: {list(METHODS)}")
    if options.steps < 1 or not options.bounds > 1 or not options.learning_rate > 0:
        raise ValueError(f"steps={options.steps} must be >= 1, bounds={options.bounds} > 1 and "
                         f"learning_rate={options.learning_rate} > 0")
    if options.max_gap < 1:
        raise ValueError(f"max_gap={options.max_gap} must be >= 1 day")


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
        f = jnp.clip(feed / (params.ration_max * w), 0.0, 1.0)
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
    """(K,) scaled log residuals of the weighings after the first."""
    w = trajectory(with_coefficients(base, names, log_values), data)
    return (jnp.log(w[data.at]) - data.log_weight) / data.scale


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


@functools.partial(jax.jit, static_argnums=(0, 3))
def _solve(names: tuple[str, ...], base: growth.GrowthParams, data: Data, options: Options):
    start = jnp.log(jnp.stack([jnp.float32(getattr(base, n)) for n in names]))
    to_log = lambda u: start + jnp.float32(math.log(options.bounds)) * jnp.tanh(u)  # noqa: E731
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
    counted = np.isfinite(np.asarray(data.scale))  # padding (padded_to) is no residual
    jac, r = jac[counted], r[counted]
    n, p = jac.shape
    hessian = jac.T @ jac
    eigenvalues, vectors = np.linalg.eigh(hessian)
    top = max(float(eigenvalues[-1]), 1e-300)
    flat = [i for i in range(p) if eigenvalues[i] / top < FLAT_RATIO]
    unidentified = {names[k]: "a flat direction of the fit (the records cannot tell it apart from "
                    + ", ".join(names[j] for j in range(p) if j != k and abs(vectors[j, i]) > 0.1) + ")"
                    for i in flat for k in range(p) if abs(vectors[k, i]) > 0.1}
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
        at_bound = abs(result.log_values[i] - math.log(getattr(base, name))) > math.log(options.bounds) * 0.999
        if reason is None and not math.isfinite(se):
            reason = "no residual degrees of freedom to estimate the error from (give n_weighed and weight_sd)"
        elif reason is None and at_bound:
            reason = f"the fit ends at its bound (preset x or / bounds={options.bounds:g}): the records do not hold it"
        elif reason is None and se > LOOSE_SE:
            reason = (f"its 95 % interval spans a factor {math.exp(2 * Z95 * se):.3g}: the records barely "
                      f"constrain it")
        verdicts[name] = (reason, at_bound)
    return result, spread, verdicts


def calibrate(path: str | Path | records.Records, options: Options | None = None,
              base: growth.GrowthParams | None = None, padded_to: tuple[int, int] | None = None) -> dict:
    """Fit the model to the records at ``path`` (or loaded :class:`~aquajax.records.Records`),
    starting from ``base`` (default: the preset ``options.preset``; ``options`` default:
    :class:`Options`()); the content of ``calibration.json``. ``padded_to``: see :func:`data_of`.

    A coefficient the records barely constrain or push to a bound is held at its preset value and
    the others are fitted again without it (``used`` is then the preset's); coefficients the
    records fix only together (a flat direction, a correlation near 1) keep their joint fit, which
    reproduces the records."""
    options = Options() if options is None else options
    check(options)
    rec = path if isinstance(path, records.Records) else records.load(path, options.max_gap)
    base = growth.preset(options.preset) if base is None else base
    data = data_of(rec, options, padded_to)
    known_scale = not np.isnan(rec.weight_se[np.flatnonzero(rec.weighed)[1:]]).all()
    result, spread, verdicts = _assessed(options.fit, base, data, options, known_scale)
    held = tuple(n for n, (reason, bound) in verdicts.items()
                 if reason and (bound or reason.startswith("its 95 % interval")))
    names = options.fit
    if held and len(held) < len(names):
        names = tuple(n for n in options.fit if n not in held)
        first = verdicts
        result, spread, verdicts = _assessed(names, base, data, options, known_scale)
        verdicts.update({n: (first[n][0] + "; held at its preset value, the others fitted without it", first[n][1])
                         for n in held})
    fitted = with_coefficients(base, names, jnp.asarray(result.log_values))
    coefficients = {}
    for name in options.fit:
        reason, at_bound = verdicts[name]
        i = names.index(name) if name in names else None
        value = float(getattr(fitted, name))
        se = spread["se"][i] if i is not None else math.nan
        coefficients[name] = {
            "value": None if reason else value, "used": value, "preset": float(getattr(base, name)),
            "se": None if reason else value * se,
            "ci95": None if reason else [value * math.exp(-Z95 * se), value * math.exp(Z95 * se)],
            "identifiable": reason is None, "reason": reason, "at_bound": bool(at_bound)}
    model = np.asarray(trajectory(fitted, data), float)[: len(rec.day)]
    preset_model = np.asarray(trajectory(base, data), float)[: len(rec.day)]
    weighed = np.flatnonzero(rec.weighed)
    se_g = [None if np.isnan(x) else float(x) for x in rec.weight_se]
    rows = [{"day": int(rec.day[i]), "observed_g": float(rec.weight[i]), "fitted_g": float(model[i]),
             "preset_g": float(preset_model[i]), "se_g": se_g[i], "residual_g": float(model[i] - rec.weight[i])}
            for i in weighed]
    errors = np.array([row["residual_g"] for row in rows[1:]])
    log_errors = np.log(model[weighed[1:]]) - np.log(rec.weight[weighed[1:]])
    return {"records": rec.path, "preset": options.preset, "fit": list(options.fit), "fitted_jointly": list(names),
            "method": options.method, "bounds": options.bounds, "coefficients": coefficients,
            "correlation": {"names": list(names), "matrix": spread["correlation"]},
            "weighings": rows, "rmse_g": float(np.sqrt(np.mean(errors ** 2))),
            "rmse_log": float(np.sqrt(np.mean(log_errors ** 2))),
            "dof": spread["dof"], "loss": result.loss, "iterations": result.iterations,
            "converged": result.converged, "days": [int(rec.day[0]), int(rec.day[-1])],
            "trajectory": {"day": rec.day.tolist(), "fitted_g": model.tolist(), "preset_g": preset_model.tolist()}}


def coefficients_of(path: str | Path) -> tuple[str, dict[str, float]]:
    """(preset, coefficient -> value) of a ``calibration.json``: the model it calibrated."""
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"growth.calibration={str(path)!r} does not exist (write one with aquajax-calibrate)")
    try:
        content = json.loads(path.read_text())
        return content["preset"], {k: float(v["used"]) for k, v in content["coefficients"].items()}
    except (ValueError, KeyError, TypeError) as err:
        raise ValueError(f"growth.calibration={str(path)!r} is not a calibration.json of aquajax-calibrate "
                         f"({err})") from None


def figure(result: dict, out: Path) -> None:
    """``fit.png``: the weighings (with their 95 % error bars where known), the fitted and the
    preset model."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4))
    t = result["trajectory"]
    ax.plot(t["day"], t["preset_g"], "C7--", lw=1.2, label=f"preset {result['preset']}")
    fitted = ", ".join(f"{k} {v['used']:.4g}" for k, v in result["coefficients"].items())
    ax.plot(t["day"], t["fitted_g"], "C0", lw=1.5, label=f"calibrated ({fitted})")
    rows = result["weighings"]
    se = [Z95 * (r["se_g"] or 0.0) for r in rows]
    ax.errorbar([r["day"] for r in rows], [r["observed_g"] for r in rows], yerr=se, fmt="ko", ms=3, lw=1,
                label="weighings")
    ax.set_xlabel("day")
    ax.set_ylabel("mean weight (g)")
    ax.set_title(f"calibration to {Path(result['records']).name}: RMSE {result['rmse_g']:.2f} g", fontsize=10)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "fit.png", dpi=120)
    plt.close(fig)


def parse(argv: list[str] | None) -> tuple[Path, Options, Path]:
    parser = argparse.ArgumentParser(
        prog="aquajax-calibrate", description="Fit the growth model's coefficients to a farm's records.",
        epilog="example: aquajax-calibrate docs/examples/farm_records.csv fit=[h,kmin] growth=thailand "
               "out=calibration; then any command: growth.calibration=calibration/calibration.json")
    parser.add_argument("records", type=Path, help="CSV: day,weight,feed_g[,n_weighed,weight_sd][,temperature,DO,UIA]")
    parser.add_argument("settings", nargs="*", help="fit=[h,kmin] growth=PRESET out=DIR method=lbfgs|adam steps=N "
                        "bounds=X learning_rate=X temperature=C DO=X UIA=X max_gap=DAYS")
    args = parser.parse_args(argv)
    kinds = {"steps": int, "max_gap": int, "bounds": float, "learning_rate": float, "temperature": float,
             "DO": float, "UIA": float}
    opts = settings.key_values(args.settings, ("fit", "growth", "out", "method", *kinds))
    given = {key: settings.number(opts, key, kind) for key, kind in kinds.items() if key in opts}
    if "fit" in opts:
        given["fit"] = settings.names(opts["fit"])
    if "growth" in opts:
        given["preset"] = opts["growth"]
    if "method" in opts:
        given["method"] = opts["method"]
    return args.records, Options(**given), Path(opts.get("out", "calibration"))


def main(argv: list[str] | None = None) -> None:
    try:
        path, options, out = parse(argv)
        result = calibrate(path, options)
    except ValueError as err:
        print(f"aquajax-calibrate: error: {err}", file=sys.stderr)
        sys.exit(2)
    out.mkdir(parents=True, exist_ok=True)
    (out / "calibration.json").write_text(json.dumps(result, indent=2) + "\n")
    figure(result, out)
    for name, c in result["coefficients"].items():
        if c["identifiable"]:
            low, high = c["ci95"]
            print(f"[aquajax] {name} = {c['value']:.5g} (95 % interval {low:.5g}-{high:.5g}; preset {c['preset']:.5g})"
                  f"{'  at its bound' if c['at_bound'] else ''}")
        else:
            print(f"[aquajax] {name}: not identifiable: {c['reason']} (the model uses {c['used']:.5g})")
    print(f"[aquajax] RMSE {result['rmse_g']:.3f} g over {len(result['weighings']) - 1} weighings; "
          f"{'converged' if result['converged'] else 'not converged'} in {result['iterations']} iterations")
    print(f"[aquajax] outputs in {out}; use the model with growth.calibration={out / 'calibration.json'}")


if __name__ == "__main__":
    main()
