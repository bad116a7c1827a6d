"""Desired growth trajectories w^d(t), in g per fish, one value per day.

The built-in curve is the Thailand experiment of Dampin et al. (2012) that the
paper tracks: mean weight of Nile tilapia measured every 28 days (13 points over
336 days), linearly interpolated to daily values. The paper's runs use days
1..336 (w0 = 6.24 g at day 1, 433.33 g at day 336). A user trajectory is a CSV
file with columns ``day`` and ``weight``; it is interpolated to daily values in
the same way.
"""

from __future__ import annotations

import csv
import math
from pathlib import Path
from typing import NamedTuple

import numpy as np

# Dampin et al. (2012), as reproduced in the paper's Fig. 5-6: day, mean weight (g).
THAILAND_DAYS = (0, 28, 56, 84, 112, 140, 168, 196, 224, 252, 280, 308, 336)
THAILAND_WEIGHTS = (
    5.57, 24.46, 65.42, 113.61, 157.44, 195.92, 243.00,
    273.22, 312.76, 338.12, 343.88, 400.81, 433.33,
)


class Reference(NamedTuple):
    """A daily reference trajectory."""

    day: np.ndarray  # (D,) int, culture day of each value
    weight: np.ndarray  # (D,) float, desired weight, g
    name: str  # where it came from

    @property
    def w0(self) -> float:
        """Initial (stocking) weight, g."""
        return float(self.weight[0])

    @property
    def n_steps(self) -> int:
        """Number of daily decisions from the first to the last day."""
        return len(self.day) - 1


def interpolate_daily(
    days: np.ndarray, weights: np.ndarray, first: int | None = None, last: int | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Linear interpolation of measured points to every integer day in [first, last]."""
    first = math.ceil(days[0]) if first is None else first
    last = math.floor(days[-1]) if last is None else last
    if not days[0] <= first < last <= days[-1]:
        raise ValueError(
            f"reference days [{first}, {last}] must lie inside the measured range "
            f"[{days[0]}, {days[-1]}] and hold at least two days"
        )
    grid = np.arange(first, last + 1)
    return grid, np.interp(grid, days, weights)


def thailand(first: int = 1, last: int = 336) -> Reference:
    """The built-in Thailand trajectory, daily, for days ``first..last`` (default 1..336)."""
    day, weight = interpolate_daily(
        np.asarray(THAILAND_DAYS, float), np.asarray(THAILAND_WEIGHTS, float), first, last
    )
    return Reference(day=day, weight=weight, name="thailand")


def load_csv(path: str | Path) -> Reference:
    """Read a user trajectory (CSV with header columns ``day`` and ``weight``).

    Raises:
      ValueError: one line naming the file and the problem (missing file or
        column, non-numeric or NaN value, days not strictly increasing,
        non-positive weight, fewer than two points).
    """
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"reference file {str(path)!r} does not exist")
    with path.open(newline="") as handle:
        reader = csv.DictReader(handle)
        columns = [c.strip().lower() for c in (reader.fieldnames or [])]
        for needed in ("day", "weight"):
            if needed not in columns:
                raise ValueError(
                    f"reference file {str(path)!r} has no column {needed!r} "
                    f"(columns: {columns}); expected a header 'day,weight'"
                )
        rows = [{k.strip().lower(): val for k, val in row.items() if k} for row in reader]
    values = {"day": [], "weight": []}
    for line, row in enumerate(rows, start=2):
        for column in ("day", "weight"):
            text = (row.get(column) or "").strip()
            try:
                number = float(text)
            except ValueError:
                raise ValueError(
                    f"reference file {str(path)!r} line {line}: {column}={text!r} is not a number"
                ) from None
            if not math.isfinite(number):
                raise ValueError(
                    f"reference file {str(path)!r} line {line}: {column}={text!r} is not finite"
                )
            values[column].append(number)
    days, weights = np.asarray(values["day"]), np.asarray(values["weight"])
    if len(days) < 2:
        raise ValueError(f"reference file {str(path)!r} needs at least 2 rows, got {len(days)}")
    steps = np.diff(days)
    if np.any(steps <= 0):
        bad = int(np.argmax(steps <= 0)) + 1
        raise ValueError(
            f"reference file {str(path)!r}: days must be strictly increasing, "
            f"got day {days[bad]} after {days[bad - 1]}"
        )
    if np.any(weights <= 0):
        bad = int(np.argmax(weights <= 0))
        raise ValueError(
            f"reference file {str(path)!r}: weight must be > 0 g, got {weights[bad]} on day {days[bad]}"
        )
    day, weight = interpolate_daily(days, weights)
    return Reference(day=day, weight=weight, name=str(path))
