"""Output files of a training run: metrics.json, q_tables.npz, schedule.csv, baselines.json,
baselines_schedule.csv."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np

from aquajax.metrics import METRICS
from aquajax.pipeline import PointResult
from aquajax.reference import Reference

SUMMARY_METRICS = ("mape", "mape_ref", "mae", "rmse", "total_food", "final_weight", "fcr", "episodes")


def best_seed(result: PointResult) -> int:
    """Index of the seed with the lowest MAPE (the plan handed to a farm)."""
    return int(np.nanargmin(result.metrics["mape"]))


def metric_summary(result: PointResult) -> dict:
    """{metric: {"mean", "std", "per_seed"}} over the seeds of one point."""
    values = dict(result.metrics, episodes=result.episodes)
    out = {}
    for name in SUMMARY_METRICS:
        x = np.asarray(values[name], float)
        out[name] = {"mean": float(np.mean(x)), "std": float(np.std(x)),
                     "per_seed": [float(v) for v in x]}
    x = np.asarray(result.objective, float)
    out["objective"] = {"mean": float(np.mean(x)), "std": float(np.std(x)), "per_seed": [float(v) for v in x]}
    if result.dp_agreement is not None:
        x = np.asarray(result.dp_agreement, float)
        out["dp_agreement"] = {"mean": float(np.mean(x)), "per_seed": [float(v) for v in x]}
    out["converged"] = [bool(c) for c in result.converged]
    out["best_seed"] = best_seed(result)
    return out


def write_metrics(path: Path, result: PointResult, settings: dict) -> dict:
    summary = metric_summary(result)
    payload = dict(summary, point=result.point, settings=settings)
    Path(path).write_text(json.dumps(payload, indent=2) + "\n")
    return summary


def write_tables(path: Path, result: PointResult) -> None:
    np.savez_compressed(
        path, q=result.q, episodes=result.episodes, converged=result.converged,
        policy=np.argmax(result.q, axis=-1).astype(np.int32),
        policy_changes=result.policy_changes.astype(np.int32),
    )


def write_schedule(path: Path, result: PointResult, ref: Reference, seed: int) -> None:
    """Day-by-day feeding plan of one seed's greedy policy (the final day has no action)."""
    r = result.rollout
    with Path(path).open("w", newline="") as handle:
        out = csv.writer(handle)
        out.writerow(["day", "reference_weight_g", "weight_g", "feeding_level", "ration_g_per_fish",
                      "temperature_C"])
        n = len(r.f[seed])
        for i, day in enumerate(ref.day[: n + 1]):
            row = [int(day), f"{r.w_ref[seed][i]:.3f}", f"{r.w[seed][i]:.3f}"]
            if i < n:
                row += [f"{r.f[seed][i]:.4f}", f"{r.ration[seed][i]:.4f}", f"{r.T[seed][i]:.2f}"]
            else:
                row += ["", "", ""]
            out.writerow(row)


def baseline_summary(result: PointResult) -> dict:
    """{baseline: {metric: value, "objective", "seconds"}} of the baselines that ran."""
    return {name: dict({m: b.metrics[m] for m in METRICS}, objective=b.objective, seconds=b.seconds)
            for name, b in result.baselines.items()}


def write_baselines(path: Path, result: PointResult) -> dict:
    """baselines.json: each baseline's metrics beside Q-learning's mean over seeds."""
    summary = baseline_summary(result)
    q = {m: float(np.mean(result.metrics[m])) for m in METRICS}
    q["objective"] = float(np.mean(result.objective))
    payload = {"baselines": summary, "q_learning_mean": q, "point": result.point}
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
