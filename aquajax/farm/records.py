"""A farm's records: weighings, rations and water, one row per day, read from a CSV and checked.

Columns (header names; any order; extra columns are ignored):

- ``day``: culture day (a whole number), strictly increasing;
- ``weight``: mean weight of the fish weighed that day, g; blank on days without a weighing;
- ``feed_g``: feed given per fish that day, g; the ration of a row holds every day until the next
  row (so weekly rows mean the same daily ration all week);
- optional ``n_weighed``, ``weight_sd``: how many fish were weighed and the standard deviation of
  their weights, g; together they give the weighing's standard error ``weight_sd / sqrt(n_weighed)``;
- optional ``temperature`` (degC), ``DO``, ``UIA`` (mg/l): the day's water, interpolated linearly
  between the rows that give it, held at the first or last value outside them;
- optional ``cage``: the cage (or treatment) of the row; each cage's rows are its own records
  (:func:`load_cages`), with their own days, start weight, rations and water.

Every error is one line naming the file, the row (its line in the file) and what is allowed.
"""

from __future__ import annotations

import csv
import math
from pathlib import Path
from typing import NamedTuple

import numpy as np

from aquajax.sim import forcing

MAX_GAP_DAYS = 28  # default longest gap between two rows, days (records.load's max_gap)
MIN_WEIGHINGS = 3  # the first one starts the model; two more leave the fit something to fit
WATER = ("temperature", "DO", "UIA")


class Records(NamedTuple):
    """A farm's records, daily from the first weighing to the last (D days)."""

    day: np.ndarray  # (D,), int, culture days
    feed_g: np.ndarray  # (D,), g per fish given that day
    weighed: np.ndarray  # (D,), bool, a weighing that day
    weight: np.ndarray  # (D,), g, the weighing's mean (NaN without one)
    weight_se: np.ndarray  # (D,), g, the weighing's standard error (NaN if not given)
    water: dict[str, np.ndarray]  # name -> (D,) values, for the columns the file has
    path: str  # where they came from
    cage: str = ""  # the cage (or treatment) of the ``cage`` column; "" for a file without one


def _number(text: str, path: Path, line: int, column: str) -> float:
    return forcing.csv_number(text, f"records {str(path)!r}", line, column)


def _rows(path: Path) -> tuple[list[str], list[tuple[int, dict[str, str]]]]:
    if not path.is_file():
        raise ValueError(f"records file {str(path)!r} does not exist")
    with path.open(newline="") as handle:
        reader = csv.DictReader(handle)
        columns = [c.strip() for c in (reader.fieldnames or [])]
        rows = [(i, {k.strip(): (v or "").strip() for k, v in row.items() if k}) for i, row in
                enumerate(reader, start=2)]
    for needed in ("day", "weight", "feed_g"):
        if needed not in columns:
            raise ValueError(f"records {str(path)!r} have no column {needed!r} (columns: {columns}); "
                             f"needed: day, weight, feed_g")
    if ("n_weighed" in columns) != ("weight_sd" in columns):
        raise ValueError(f"records {str(path)!r}: n_weighed and weight_sd go together (columns: {columns})")
    return columns, rows


def _checked_days(rows, path: Path, max_gap: int) -> np.ndarray:
    days = []
    for line, row in rows:
        day = _number(row.get("day", ""), path, line, "day")
        if day != int(day):
            raise ValueError(f"records {str(path)!r} line {line}: day={row['day']!r} must be a whole number")
        if days and day <= days[-1]:
            what = "repeats" if day == days[-1] else "comes before"
            raise ValueError(f"records {str(path)!r} line {line}: day {int(day)} {what} the day of the row "
                             f"above ({int(days[-1])}); days must be strictly increasing")
        if days and day - days[-1] > max_gap:
            raise ValueError(f"records {str(path)!r} line {line}: {int(day - days[-1])} days since the row above, "
                             f"more than max_gap={max_gap}")
        days.append(day)
    return np.asarray(days, int)


def _weighing(row: dict, line: int, path: Path, spread: bool) -> tuple[float, float]:
    """(mean weight g, standard error g or NaN) of a row with a weighing."""
    weight = _number(row["weight"], path, line, "weight")
    if weight <= 0:
        raise ValueError(f"records {str(path)!r} line {line}: weight={row['weight']!r} must be > 0 g")
    if not spread or not (row.get("n_weighed") or row.get("weight_sd")):
        return weight, math.nan
    n = _number(row.get("n_weighed", ""), path, line, "n_weighed")
    sd = _number(row.get("weight_sd", ""), path, line, "weight_sd")
    if n < 1 or n != int(n):
        raise ValueError(f"records {str(path)!r} line {line}: n_weighed={row['n_weighed']!r} must be a whole "
                         f"number >= 1")
    if sd <= 0:
        raise ValueError(f"records {str(path)!r} line {line}: weight_sd={row['weight_sd']!r} must be > 0 g")
    return weight, sd / math.sqrt(n)


def load(path: str | Path, max_gap: int = MAX_GAP_DAYS) -> Records:
    """The records of ``path`` (one cage), daily from the first weighing to the last.

    Raises:
      ValueError: one line naming the row: unsorted or repeated days, a gap over ``max_gap`` days,
        a weight not above 0, a missing or negative ration, fewer than :data:`MIN_WEIGHINGS` weighings;
        or a ``cage`` column naming several cages (:func:`load_cages` reads them).
    """
    cages = load_cages(path, max_gap)
    if len(cages) > 1:
        raise ValueError(f"records {str(path)!r} hold {len(cages)} cages ({', '.join(cages)}); this reads one "
                         f"cage's records (aquajax-calibrate fits several together)")
    return next(iter(cages.values()))


def load_cages(path: str | Path, max_gap: int = MAX_GAP_DAYS) -> dict[str, Records]:
    """The records of every cage of ``path`` (the ``cage`` column; one cage "" without it), in the
    order of their first row; each cage's rows checked as :func:`load` checks one cage's."""
    path = Path(path)
    columns, rows = _rows(path)
    if not rows:
        raise ValueError(f"records {str(path)!r} have no rows")
    if "cage" not in columns:
        return {"": _one_cage(path, columns, rows, max_gap, "")}
    names = list(dict.fromkeys(row.get("cage", "") for _, row in rows))
    if "" in names:
        line = next(line for line, row in rows if not row.get("cage"))
        raise ValueError(f"records {str(path)!r} line {line}: cage is empty; name the cage of every row")
    return {name: _one_cage(path, columns, [(line, row) for line, row in rows if row["cage"] == name], max_gap, name)
            for name in names}


def _one_cage(path: Path, columns: list[str], rows: list, max_gap: int, cage: str) -> Records:
    days = _checked_days(rows, path, max_gap)
    spread = "n_weighed" in columns
    weighed = [line for line, row in rows if row.get("weight")]
    if len(weighed) < MIN_WEIGHINGS:
        of = f" of cage {cage!r}" if cage else ""
        raise ValueError(f"records {str(path)!r}{of} hold {len(weighed)} weighing(s); at least {MIN_WEIGHINGS} are "
                         f"needed (the first starts the model)")
    first, last = (next(i for i, (line, _) in enumerate(rows) if line == w) for w in (weighed[0], weighed[-1]))
    daily = np.arange(days[first], days[last] + 1)
    feed, weight, se = np.zeros(len(daily)), np.full(len(daily), np.nan), np.full(len(daily), np.nan)
    for i in range(first, last + 1):
        line, row = rows[i]
        at = days[i] - days[first]
        if row.get("weight"):
            weight[at], se[at] = _weighing(row, line, path, spread)
        if i == last:
            break
        if not row.get("feed_g"):
            raise ValueError(f"records {str(path)!r} line {line}: feed_g is missing (day {days[i]}); give the "
                             f"ration of every row before the last weighing, 0 for a day without feed")
        ration = _number(row["feed_g"], path, line, "feed_g")
        if ration < 0:
            raise ValueError(f"records {str(path)!r} line {line}: feed_g={row['feed_g']!r} must be >= 0 g")
        feed[at: days[i + 1] - days[first]] = ration
    water = {name: _water(rows, days, daily, name, path) for name in WATER if name in columns}
    return Records(day=daily, feed_g=feed, weighed=~np.isnan(weight), weight=weight, weight_se=se, water=water,
                   path=str(path), cage=cage)


def _water(rows, days: np.ndarray, daily: np.ndarray, name: str, path: Path) -> np.ndarray:
    given = [(day, forcing.check_physical(name, _number(row[name], path, line, name),
                                          f"records {str(path)!r} line {line}"))
             for day, (line, row) in zip(days, rows, strict=True) if row.get(name)]
    if not given:
        raise ValueError(f"records {str(path)!r}: column {name!r} has no value")
    at, values = zip(*given, strict=True)
    return np.interp(daily, at, values)


def write(path: str | Path, rows: list[dict]) -> None:
    """Records ``rows`` (dicts with day, weight, feed_g and optional columns) as a CSV."""
    known = ("cage", "day", "weight", "feed_g", "n_weighed", "weight_sd", *WATER)
    columns = [c for c in known if any(c in r for r in rows)]
    with Path(path).open("w", newline="") as handle:
        writer = csv.DictWriter(handle, columns, restval="")
        writer.writeheader()
        writer.writerows(rows)
