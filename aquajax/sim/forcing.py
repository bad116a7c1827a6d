"""Exogenous water conditions over the culture period, one value per step.

A :class:`Forcing` holds the water temperature (degC), dissolved oxygen and
un-ionised ammonia (mg/l) seen on each decision step. The default is the
paper's simulation setting: constant 29.7 C and non-limiting DO and UIA
(sigma = v = 1). Arrays longer than an episode are fine; a step past the end
reads the last value.
"""

from __future__ import annotations

import csv
import math
from pathlib import Path
from typing import NamedTuple

import jax
import numpy as np

Array = jax.Array

DEFAULT_TEMPERATURE = 29.7  # degC, the paper's cage temperature
DEFAULT_DO = 5.0  # mg/l, above DOcrit = 1.0 (non-limiting)
DEFAULT_UIA = 0.0  # mg/l, below UIAcrit = 0.06 (non-limiting)


class Forcing(NamedTuple):
    """Water conditions per step (leaves may carry leading batch axes)."""

    T: Array  # (D,), degC
    DO: Array  # (D,), mg/l
    UIA: Array  # (D,), mg/l


def constant(
    n_days: int,
    T: float = DEFAULT_TEMPERATURE,
    DO: float = DEFAULT_DO,
    UIA: float = DEFAULT_UIA,
) -> Forcing:
    """Constant conditions for ``n_days`` steps."""
    if n_days < 1:
        raise ValueError(f"forcing length n_days={n_days} must be >= 1")
    for name, value in (("DO", DO), ("UIA", UIA)):
        if not np.isfinite(value) or value < 0:
            raise ValueError(f"forcing {name}={value} must be a finite value >= 0 mg/l")
    if not np.isfinite(T):
        raise ValueError(f"forcing temperature T={T} must be finite")
    full = lambda x: np.full(n_days, float(x), np.float32)  # noqa: E731
    return Forcing(T=full(T), DO=full(DO), UIA=full(UIA))


def columns(path: str | Path) -> list[str]:
    """The column names of a forcing CSV's header (stripped), or [] if the file is missing."""
    path = Path(path)
    if not path.is_file():
        return []
    with path.open(newline="") as handle:
        return [c.strip() for c in (csv.DictReader(handle).fieldnames or [])]


# The values water can hold on a farm, checked in every record and forcing file (a value outside is
# a typing or unit error, e.g. DO in % saturation or a temperature in Fahrenheit): name -> (low,
# high, unit). Liquid fresh water of a fish farm; DO up to supersaturation with pure oxygen; UIA
# two orders of magnitude above what kills tilapia.
PHYSICAL = {"temperature": (0.0, 45.0, "degC"), "DO": (0.0, 30.0, "mg/l"), "UIA": (0.0, 10.0, "mg/l")}


def check_physical(name: str, value: float, where: str) -> float:
    """``value`` of water column ``name`` (a key of :data:`PHYSICAL`); ValueError naming ``where``
    (file and line or day) and the physical range otherwise."""
    low, high, unit = PHYSICAL[name]
    if not low <= value <= high:
        raise ValueError(f"{where}: {name}={value:g} {unit} is outside the physical range [{low:g}, {high:g}] {unit} "
                         f"of a farm's water")
    return value


def csv_number(text: str, where: str, line: int, column: str) -> float:
    """The finite number a CSV cell holds; else ValueError naming ``where`` (the file), the line
    and the column."""
    try:
        value = float(text)
    except ValueError:
        raise ValueError(f"{where} line {line}: {column}={text!r} is not a number") from None
    if not math.isfinite(value):
        raise ValueError(f"{where} line {line}: {column}={text!r} is not finite")
    return value


def load_csv(path: str | Path, first_day: int, n_days: int, temperature: bool = True) -> Forcing:
    """Water conditions from a CSV (header ``day,temperature`` and optionally ``DO``, ``UIA``).

    Values are interpolated linearly to the ``n_days`` days from ``first_day``
    (the culture days); days outside the file's range take its first or last value.
    A missing ``DO`` or ``UIA`` column means non-limiting values (``DEFAULT_DO``,
    ``DEFAULT_UIA``). With ``temperature=False`` (tanks, whose temperature is an
    action) the temperature column may be absent; ``T`` is then ``DEFAULT_TEMPERATURE``.
    The values are not checked against a growth model's range here
    (``aquajax.config.resolve`` does that).

    Raises:
      ValueError: one line naming the file and the problem.
    """
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"forcing file {str(path)!r} does not exist")
    with path.open(newline="") as handle:
        reader = csv.DictReader(handle)
        columns = [c.strip() for c in (reader.fieldnames or [])]
        for needed in ("day", "temperature") if temperature else ("day",):
            if needed not in columns:
                raise ValueError(f"forcing file {str(path)!r} has no column {needed!r} (columns: {columns})")
        rows = [{k.strip(): v for k, v in row.items() if k} for row in reader]
    names = [c for c in ("day", "temperature", "DO", "UIA") if c in columns]
    data = {c: [] for c in names}
    for line, row in enumerate(rows, start=2):
        for c in names:
            value = csv_number((row.get(c) or "").strip(), f"forcing file {str(path)!r}", line, c)
            data[c].append(value if c == "day" else check_physical(c, value, f"forcing file {str(path)!r} line {line}"))
    days = np.asarray(data["day"])
    if len(days) < 1 or np.any(np.diff(days) <= 0):
        raise ValueError(f"forcing file {str(path)!r}: days must be strictly increasing and non-empty")
    grid = np.arange(first_day, first_day + n_days)
    at = {c: np.interp(grid, days, data[c]) for c in names if c != "day"}
    T = at.get("temperature", np.full(len(grid), DEFAULT_TEMPERATURE))
    return profile(T, at.get("DO"), at.get("UIA"))


def profile(T, DO=None, UIA=None) -> Forcing:
    """Forcing from per-day sequences (DO and UIA default to non-limiting values)."""
    T = np.asarray(T, np.float32)
    if T.ndim != 1 or len(T) < 1:
        raise ValueError(f"temperature profile must be a non-empty 1-D sequence, got shape {T.shape}")
    DO = np.full_like(T, DEFAULT_DO) if DO is None else np.asarray(DO, np.float32)
    UIA = np.full_like(T, DEFAULT_UIA) if UIA is None else np.asarray(UIA, np.float32)
    for name, arr in (("DO", DO), ("UIA", UIA)):
        if arr.shape != T.shape:
            raise ValueError(f"{name} profile shape {arr.shape} differs from temperature's {T.shape}")
        if not np.all(np.isfinite(arr)) or np.any(arr < 0):
            raise ValueError(f"{name} profile must hold finite values >= 0 mg/l")
    if not np.all(np.isfinite(T)):
        raise ValueError("temperature profile must hold finite values")
    return Forcing(T=T, DO=DO, UIA=UIA)
