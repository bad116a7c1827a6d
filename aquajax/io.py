"""Output files of a training run: metrics.json, q_tables.npz, schedule.csv."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np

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
