"""Simulated farms: records of fish grown by a known model, to test calibration and advice on.

    rows = farmsim.simulated(growth.preset("thailand", h=0.75), days=200, n_weighed=30)
    records.write("farm.csv", rows)
"""

from __future__ import annotations

import numpy as np

from aquajax.farm import calibrate
from aquajax.sim import forcing, growth


def simulated(params, days: int, level=0.8, every: int = 14, n_weighed: int = 0, cv: float = 0.2,
              seed: int = 0, w0: float = 5.0, temperature: float = 29.7) -> list[dict]:
    """Records of a simulated farm: fish grown by ``params`` (growth.GrowthParams) from ``w0`` g,
    fed at feeding level ``level`` (a number, or one per day (days,)) in constant water, weighed
    on day 1, every ``every`` days and on the last day; with ``n_weighed`` > 0 each weighing is
    the mean of that many fish whose weights scatter around the model's with coefficient of
    variation ``cv`` (NumPy seed ``seed``), with their standard deviation; else the model's weight
    itself. Rows as :func:`aquajax.farm.records.write` takes."""
    steps = days - 1
    data = calibrate.Data(feed_g=np.zeros(steps, np.float32), T=np.full(steps, temperature, np.float32),
                          DO=np.full(steps, forcing.DEFAULT_DO, np.float32), UIA=np.zeros(steps, np.float32),
                          w0=np.float32(w0), at=np.zeros(0, int), log_weight=np.zeros(0, np.float32),
                          scale=np.zeros(0, np.float32))
    levels = np.broadcast_to(np.asarray(level, np.float32), (days,))
    w = np.asarray(calibrate.fed_at_levels(params, data, levels), float)
    rng = np.random.default_rng(seed)
    rows = []
    for i in range(days):
        row = {"day": i + 1, "weight": "", "feed_g": f"{float(growth.daily_ration(w[i], levels[i], params)):.6g}"}
        if i % every == 0 or i == days - 1:
            if n_weighed:
                fish = w[i] * (1.0 + cv * rng.standard_normal(n_weighed))
                row.update(weight=f"{fish.mean():.6g}", n_weighed=n_weighed, weight_sd=f"{fish.std(ddof=1):.6g}")
            else:
                row["weight"] = f"{w[i]:.7g}"
        rows.append(row)
    return rows
