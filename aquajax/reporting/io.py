"""Output files of a training run: metrics.json, q_tables.npz, schedule.csv, baselines.json,
baselines_schedule.csv."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np

from aquajax.evaluation.metrics import METRICS
from aquajax.experiment.pipeline import PointResult
from aquajax.sim import growth
from aquajax.sim.reference import Reference

SUMMARY_METRICS = ("mape", "mape_ref", "mae", "rmse", "total_food", "final_weight", "fcr", "episodes")


def best_seed(result: PointResult) -> int:
    """Index of the seed with the lowest MAPE (the plan handed to a farm)."""
    return int(np.nanargmin(result.metrics["mape"]))


def _stats(name: str, values) -> dict:
    """{"mean", "std", "median", "iqr", "worst", "per_seed"} of ``values`` over the seeds where
    they are finite (see :func:`metric_summary`)."""
    x = np.asarray(values, float).ravel()
    ok = np.isfinite(x)
    finite = x[ok]
    entry = {"mean": float(np.mean(finite)) if ok.any() else None,
             "std": float(np.std(finite)) if ok.any() else None,
             "median": float(np.median(finite)) if ok.any() else None,
             "iqr": [float(v) for v in np.percentile(finite, [25, 75])] if ok.any() else None,
             "worst": float(np.max(finite)) if ok.any() else None,
             "per_seed": [float(v) if np.isfinite(v) else None for v in x]}
    if not ok.all():
        why = "final weight <= initial weight" if name == "fcr" else "not a finite number"
        entry["undefined"] = f"{why} for {int((~ok).sum())} of {len(x)} seeds"
    return entry


def metric_summary(result: PointResult) -> dict:
    """{metric: {"mean", "std", "median", "iqr", "worst", "per_seed"}} over the seeds of one point.

    ``iqr`` is the interquartile range [25th, 75th percentile] (numpy's linear interpolation);
    ``worst`` the largest value over the seeds (the worst seed for MAPE). Seeds are heavy-tailed
    (a few fail at 40 % MAPE while most sit near 4 %), so the median and IQR say what a typical
    seed does where the mean is moved by one.

    A value that is not finite is written as ``null`` (never JSON's invalid ``NaN``). The FCR of a
    seed whose fish did not gain weight is undefined (``metrics.fcr`` gives NaN): its
    ``per_seed`` entry is ``null``, ``mean`` and ``std`` are over the seeds where it is defined
    (``null`` if there are none), and an ``"undefined"`` field gives the reason and the count,
    e.g. ``"final weight <= initial weight for 1 of 2 seeds"``. Without undefined seeds the entry
    has no ``"undefined"`` field.
    """

    values = dict(result.metrics, episodes=result.episodes)
    out = {name: _stats(name, values[name]) for name in SUMMARY_METRICS}
    out["objective"] = _stats("objective", result.objective)
    if result.dp_agreement is not None:
        out["dp_agreement"] = {k: v for k, v in _stats("dp_agreement", result.dp_agreement).items()
                               if k in ("mean", "per_seed")}
    if result.converged is not None:  # a table's stopping rule (a deep learner has none)
        out["converged"] = [bool(c) for c in result.converged]
    out["best_seed"] = best_seed(result)
    return out


def write_metrics(path: Path, result: PointResult, settings: dict) -> dict:
    summary = metric_summary(result)
    payload = dict(summary, point=result.point, settings=settings)
    Path(path).write_text(json.dumps(payload, indent=2) + "\n")
    return summary


def write_tables(path: Path, result: PointResult, setup) -> None:
    """q_tables.npz: the tables and what is needed to read them without aquajax.

    State s = t_bin * n_wbins + w_bin; action a = i_feed * n_temp + i_temp. ``policy`` (seeds, S)
    is the action each table deploys under the rule ``unvisited`` (:mod:`aquajax.tabular.policy`: the
    argmax, or the argmax over the actions ``tried`` (seeds, S, A) in training and the nearest
    visited weight bin's action in a state never visited), which every evaluation and
    ``schedule.csv`` follow.
    ``weight_edges_g`` (n_wbins + 1,) are the weight bins' edges (the first bin also holds
    lighter fish, the last edge is inf); ``time_edges_days`` (n_tbins + 1,) the time bins'
    edges in decision steps (the last bin also holds the steps past the culture period).
    """
    grid = setup.static.grid
    w_edges = grid.w_min + grid.dw * np.arange(grid.n_wbins + 1, dtype=float)
    w_edges[-1] = np.inf
    t_edges = grid.dt * np.arange(grid.n_tbins + 1)
    temperatures = np.asarray(setup.params.env.temperatures)
    if setup.static.env.system == "cage":
        temperatures = np.full(1, np.nan)  # a cage's temperature is the water's, not an action
    np.savez_compressed(
        path, q=result.q, episodes=result.episodes, converged=result.converged,
        policy=result.policy.astype(np.int32), tried=result.tried, unvisited=np.asarray(setup.unvisited),
        policy_changes=result.policy_changes.astype(np.int32),
        feed_levels=np.asarray(setup.params.env.feed_levels), temperatures_C=temperatures,
        n_temp=np.asarray(setup.static.env.n_temp), weight_edges_g=w_edges, time_edges_days=t_edges,
    )


def write_schedule(path: Path, result: PointResult, ref: Reference, seed: int, stocking: int = 1) -> None:
    """Day-by-day feeding plan of one seed's greedy policy (the final day has no action): per fish,
    and per cage (or tank) of ``stocking`` fish, with the cumulative feed."""
    r = result.rollout
    with Path(path).open("w", newline="") as handle:
        out = csv.writer(handle)
        out.writerow(["day", "reference_weight_g", "weight_g", "feeding_level", "ration_g_per_fish",
                      "temperature_C", f"ration_kg_per_cage_of_{stocking}", "cumulative_feed_g_per_fish",
                      f"cumulative_feed_kg_per_cage_of_{stocking}"])
        n = len(r.f[seed])
        total = 0.0
        for i, day in enumerate(ref.day[: n + 1]):
            row = [int(day), f"{r.w_ref[seed][i]:.3f}", f"{r.w[seed][i]:.3f}"]
            if i < n:
                ration = float(r.ration[seed][i])
                total += ration
                row += [f"{r.f[seed][i]:.4f}", f"{ration:.4f}", f"{r.T[seed][i]:.2f}",
                        f"{ration * stocking / 1000:.4f}", f"{total:.3f}", f"{total * stocking / 1000:.4f}"]
            else:
                row += ["", "", "", "", f"{total:.3f}", f"{total * stocking / 1000:.4f}"]
            out.writerow(row)


def write_policy_table(path: Path, result: PointResult, setup, seed: int) -> None:
    """policy.csv: one seed's table as a person can follow it, a row per time bin (days) and weight
    class, the ration to give: feeding level, % of body weight, g per fish at the class's middle
    weight (its lower edge for the open top class) and kg per cage of ``setup.stocking`` fish.
    Unlike schedule.csv it holds for fish off the model's trajectory too (weigh, find the row)."""
    grid, cfg, env_params = setup.static.grid, setup.static.env, setup.params.env
    levels = np.asarray(env_params.feed_levels)
    temperatures = np.asarray(env_params.temperatures)
    water = np.asarray(env_params.forcing.T)
    days = np.asarray(setup.reference.day)
    with Path(path).open("w", newline="") as handle:
        out = csv.writer(handle)
        out.writerow(["first_day", "last_day", "weight_from_g", "weight_to_g", "feeding_level", "temperature_C",
                      "ration_percent_body_weight", "ration_g_per_fish", f"ration_kg_per_cage_of_{setup.stocking}",
                      "visited_in_training"])
        for tb in range(grid.n_tbins):
            first, last = tb * grid.dt, min((tb + 1) * grid.dt, cfg.horizon) - 1
            if first >= cfg.horizon:
                break
            for wb in range(grid.n_wbins):
                s = tb * grid.n_wbins + wb
                action = int(result.policy[seed, s])
                f = float(levels[action // cfg.n_temp])
                T = temperatures[action % cfg.n_temp] if cfg.system == "tank" else water[min(first, len(water) - 1)]
                low = grid.w_min + wb * grid.dw
                top = wb == grid.n_wbins - 1
                w = low if top else low + grid.dw / 2
                ration_max = float(growth.max_ration(np.float32(w), env_params.growth))  # of body weight per day
                grams = ration_max * f * w
                out.writerow([int(days[first]), int(days[last]), f"{low:.2f}", "" if top else f"{low + grid.dw:.2f}",
                              f"{f:.4f}", f"{float(T):.2f}", f"{100 * ration_max * f:.3f}", f"{grams:.4f}",
                              f"{grams * setup.stocking / 1000:.4f}", int(bool(result.tried[seed, s].any()))])


def baseline_summary(result: PointResult) -> dict:
    """{baseline: {metric: value, "objective", "seconds"}} of the baselines that ran.

    A value that is not finite is ``null`` (never JSON's invalid ``NaN``). A baseline whose fish
    did not gain weight has an undefined FCR (``metrics.fcr`` gives NaN): ``"fcr": null`` and a
    reason beside it, ``"fcr_undefined": "final weight <= initial weight"`` (present only then).
    """

    def row(b) -> dict:
        out = {}
        for key, value in dict({m: b.metrics[m] for m in METRICS}, objective=b.objective).items():
            value = float(value)
            out[key] = value if np.isfinite(value) else None
            if out[key] is None:
                out[f"{key}_undefined"] = ("final weight <= initial weight" if key == "fcr"
                                           else "not a finite number")
        out["seconds"] = b.seconds
        return out

    return {name: row(b) for name, b in result.baselines.items()}


def write_baselines(path: Path, result: PointResult) -> dict:
    """baselines.json: each baseline's metrics beside the learner's mean over seeds (``learner_mean``)."""
    summary = baseline_summary(result)
    q = {m: _stats(m, result.metrics[m])["mean"] for m in METRICS}
    q["objective"] = float(np.mean(result.objective))
    payload = {"baselines": summary, "learner_mean": q, "point": result.point}
    if result.dp_agreement is not None:
        payload["dp_agreement_mean"] = float(np.mean(result.dp_agreement))
    Path(path).write_text(json.dumps(payload, indent=2) + "\n")
    return summary


def write_baseline_schedule(path: Path, result: PointResult, ref: Reference) -> None:
    """Day, reference weight, and each baseline's weight, feeding level and temperature."""
    names = list(result.baselines)
    with Path(path).open("w", newline="") as handle:
        out = csv.writer(handle)
        out.writerow(["day", "reference_weight_g"]
                     + [f"{n}_{c}" for n in names for c in ("weight_g", "feeding_level", "temperature_C")])
        first = next(iter(result.baselines.values())).rollout
        n_steps = len(first.f)
        for i, day in enumerate(ref.day[: n_steps + 1]):
            row = [int(day), f"{first.w_ref[i]:.3f}"]
            for name in names:
                r = result.baselines[name].rollout
                row.append(f"{r.w[i]:.3f}")
                row += [f"{r.f[i]:.4f}", f"{r.T[i]:.2f}"] if i < n_steps else ["", ""]
            out.writerow(row)
