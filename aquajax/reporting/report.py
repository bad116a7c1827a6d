"""A table of runs, with the paper's values and conclusions beside a paper table (``aquajax-report``'s library).

Reads every ``metrics.json`` below the given directory (the jobs of a sweep and
the points of a grid) and writes one row per run: our mean +- std over seeds
for the training episodes, MAPE, MAE, RMSE, total food, final weight and FCR,
and the baselines' MAPE beside it where they ran.

When the runs are one of the paper's tables (``+experiment=paper_table4``, 5
or 6; or ``--table``), the rows are keyed by that table's settings (Table 4:
dw, dt, reward; Table 5: alpha, gamma; Table 6: t_eps), the paper's single-run
value stands beside each of ours, and each conclusion the paper draws from the
table is marked holds / does not hold / not resolved (a two-sided Mann-Whitney
rank test over the seeds of both sides, p >= 0.05) / not testable (the runs lack the rows it compares, or are not of the
paper's system), with the numbers that decide it. Any other directory gets the
same table keyed by the settings that differ between its runs.

The paper's values are copied from its Tables 4-6 (Chahid et al. 2021), all tank experiments.
"""

from __future__ import annotations

import csv
import json
import math
import statistics
from collections.abc import Callable
from pathlib import Path
from typing import NamedTuple

COLUMNS = ("episodes", "mape", "mae", "rmse", "total_food", "final_weight", "fcr")
LABELS = {"episodes": "episodes", "mape": "MAPE %", "mae": "MAE g", "rmse": "RMSE g",
          "total_food": "food g", "final_weight": "final g", "fcr": "FCR"}

# Paper Tables 4-6 (tanks on land, one run per row): key values, then COLUMNS.
PAPER = {
    "paper_table4": {
        "keys": ("dw", "dt", "reward"),
        "rows": [
            ((10, 7, "l2"), (6382, 4.86, 4.54, 5.73, 436.17, 417.19, 1.05)),
            ((10, 7, "l2_l1"), (7298, 11.67, 22.50, 28.62, 370.51, 359.38, 1.03)),
            ((10, 7, "l1"), (7740, 5.01, 4.88, 6.13, 445.89, 425.36, 1.05)),
            ((10, 10, "l2"), (4922, 6.09, 4.94, 6.23, 443.58, 425.09, 1.04)),
            ((10, 10, "l2_l1"), (6563, 12.87, 23.43, 32.46, 362.91, 350.68, 1.03)),
            ((10, 10, "l1"), (5779, 6.83, 5.20, 6.42, 434.21, 415.40, 1.05)),
            ((15, 7, "l2"), (4759, 6.22, 6.30, 8.00, 427.07, 407.66, 1.05)),
            ((15, 7, "l2_l1"), (5552, 12.09, 22.49, 29.26, 388.30, 381.44, 1.02)),
            ((15, 7, "l1"), (5132, 6.02, 5.86, 7.57, 427.44, 405.72, 1.05)),
            ((15, 10, "l2"), (6409, 7.35, 6.11, 7.58, 432.25, 412.92, 1.05)),
            ((15, 10, "l2_l1"), (4354, 10.50, 15.77, 20.16, 393.55, 380.94, 1.03)),
            ((15, 10, "l1"), (5002, 7.11, 6.49, 8.64, 423.17, 402.73, 1.05)),
        ],
    },
    "paper_table5": {
        "keys": ("alpha", "gamma"),
        "rows": [
            ((0.1, 0.1), (8001, 11.01, 21.75, 29.10, 373.34, 362.16, 1.03)),
            ((0.1, 0.5), (7312, 6.08, 7.85, 10.06, 431.82, 418.41, 1.03)),
            ((0.1, 0.7), (6748, 5.25, 5.37, 6.87, 447.60, 430.65, 1.04)),
            ((0.1, 1.0), (9171, 4.31, 4.20, 5.32, 449.58, 428.75, 1.05)),
            ((0.5, 0.1), (7014, 12.84, 20.29, 27.48, 390.46, 374.38, 1.04)),
            ((0.5, 0.5), (6572, 5.27, 5.55, 7.21, 434.87, 417.58, 1.04)),
            ((0.5, 0.7), (6455, 5.00, 4.51, 5.71, 448.74, 428.75, 1.05)),
            ((0.5, 1.0), (5968, 5.65, 4.68, 5.76, 441.60, 419.94, 1.05)),
        ],
    },
    "paper_table6": {
        "keys": ("t_eps",),
        "rows": [
            ((3000,), (26459, 5.56, 5.38, 6.73, 434.61, 415.77, 1.045)),
            ((6000,), (15294, 5.16, 5.25, 6.73, 431.43, 413.01, 1.045)),
            ((9000,), (11104, 5.16, 5.74, 7.53, 436.12, 417.80, 1.044)),
        ],
    },
}


PAPER_SYSTEM = "tank"  # the system of every paper table


class Row(NamedTuple):
    key: tuple  # values of the table's keys
    ours: dict  # column -> {"mean", "std", "per_seed"}
    paper: dict | None  # column -> value, or None when the paper has no such row
    baselines: dict = {}  # baseline name -> {metric: value} (baselines.json), empty when none ran
    system: str = PAPER_SYSTEM  # the runs' system (cage, tank)


def _key_of(settings: dict, name: str):
    if name in ("alpha", "gamma", "t_eps"):
        return round(float(settings["agent"][name]), 6)
    if name == "dw":
        return round(float(settings["dw"]), 6)
    if name == "dt":
        return int(settings["dt"])
    return settings[name]


def _settings_of(metrics: dict) -> dict:
    """Settings of one point, with the grid values of the point applied."""
    s = json.loads(json.dumps(metrics["settings"]))
    for key, value in (metrics.get("point") or {}).items():
        group, field = key.split(".", 1)
        if key == "reward.kind":
            s["reward"] = value
        elif group == "agent":
            s["agent"][field] = value
        elif key == "reward.lam":
            s["lam"] = value
    return s


def collect(root: Path) -> list[tuple[dict, dict]]:
    """(settings, metrics) of every metrics.json below ``root``; the baselines.json beside it, if
    any, is under the metrics' key "baselines"."""
    out = []
    for path in sorted(Path(root).rglob("metrics.json")):
        metrics = json.loads(path.read_text())
        beside = path.with_name("baselines.json")
        metrics["baselines"] = json.loads(beside.read_text())["baselines"] if beside.is_file() else {}
        metrics["path"] = str(path.parent)
        out.append((_settings_of(metrics), metrics))
    return out


def build_rows(table: str, found: list[tuple[dict, dict]]) -> list[Row]:
    spec = PAPER[table]
    paper = {tuple(_norm(v) for v in k): dict(zip(COLUMNS, vals, strict=True)) for k, vals in spec["rows"]}
    rows, where = [], {}
    for settings, metrics in found:
        key = tuple(_norm(_key_of(settings, k)) for k in spec["keys"])
        if key in where:
            raise ValueError(
                f"two runs of the configuration {dict(zip(spec['keys'], key, strict=True))} below the report's "
                f"directory ({where[key]} and {metrics.get('path')}); report one invocation's directory "
                f"(e.g. results/<experiment>/<mdp>/latest) or remove the stale run"
            )
        where[key] = metrics.get("path")
        system = settings.get("system", PAPER_SYSTEM)
        theirs = paper.get(key) if system == PAPER_SYSTEM else None  # a cage run has no paper row
        rows.append(Row(key, {c: metrics[c] for c in COLUMNS}, theirs, metrics.get("baselines", {}), system))
    order = list(paper)
    rows.sort(key=lambda r: order.index(r.key) if r.key in order else len(order))
    return rows


def _norm(v):
    if not isinstance(v, (int, float)):
        return v
    return int(v) if float(v).is_integer() else round(float(v), 6)


def _values(rows: list[Row], column: str, where: Callable[[tuple], bool]) -> list[float]:
    """Every seed's value of ``column`` over the rows whose key matches ``where``."""
    return [x for r in rows if where(r.key) for x in r.ours[column]["per_seed"] if x is not None]


def _mean(rows: list[Row], column: str, where: Callable[[tuple], bool]) -> tuple[float, float, int]:
    """Mean over the matching rows' seeds, its standard error, and the number of seeds."""
    values = _values(rows, column, where)
    if not values:
        return math.nan, math.nan, 0
    n = len(values)
    mean = sum(values) / n
    var = sum((x - mean) ** 2 for x in values) / max(n - 1, 1)
    return mean, math.sqrt(var / n), n


HOLDS, FAILS, UNRESOLVED, UNTESTABLE = "holds", "does not hold", "not resolved", "not testable"
# A claim "a < b" is judged by a two-sided Mann-Whitney U (Wilcoxon rank-sum) test over the seeds of
# both sides, at this level: a rank test, so that one failed seed (MAPE 40 % where the others sit
# near 4 %) cannot decide a verdict as it moves a mean.
SIGNIFICANCE = 0.05


class Conclusion(NamedTuple):
    text: str  # the paper's claim
    test: Callable[[list[Row]], tuple[str, str]]  # -> (verdict, numbers that decide it)


def rank_test(a: list[float], b: list[float]) -> tuple[float, float]:
    """(P(a < b) + P(a = b) / 2 over all pairs, two-sided p-value) of the Mann-Whitney U test
    (scipy.stats.mannwhitneyu: exact for small samples without ties, else the normal
    approximation with the tie correction)."""
    from scipy.stats import mannwhitneyu

    u_a = mannwhitneyu(a, b, alternative="two-sided")
    return 1.0 - u_a.statistic / (len(a) * len(b)), float(u_a.pvalue)


def _less(rows, column, a, b, label_a, label_b):
    """Verdict on "``column`` over the seeds of rows matching ``a`` is lower than over ``b``".

    Judged by :func:`rank_test` at :data:`SIGNIFICANCE`: "holds" or "does not hold" when the
    seeds of one side rank significantly lower, else "not resolved"; without runs on either side
    the claim is "not testable". The evidence gives each side's median and mean +- standard error.
    """
    va, vb = _values(rows, column, a), _values(rows, column, b)
    missing = [label for label, v in ((label_a, va), (label_b, vb)) if not v]
    if missing:
        return UNTESTABLE, f"No runs of {' or '.join(missing)} to compare"
    if column == "episodes" and len(set(va) | set(vb)) == 1:  # no run stopped early: nothing to compare
        return UNTESTABLE, f"Every run trained the same {va[0]:.0f} episodes (none stopped early)"
    lower, p = rank_test(va, vb)
    verdict = UNRESOLVED if p >= SIGNIFICANCE else HOLDS if lower > 0.5 else FAILS
    (ma, sa, _), (mb, sb, _) = _mean(rows, column, a), _mean(rows, column, b)
    return verdict, (f"{LABELS[column]} median {label_a} {statistics.median(va):.2f} vs {label_b} "
                     f"{statistics.median(vb):.2f} (mean {ma:.2f} +- {sa:.2f} vs {mb:.2f} +- {sb:.2f} s.e.); "
                     f"Mann-Whitney p = {p:.2g}, P({label_a} lower) = {lower:.2f}")


def _both(first, second):
    """Both parts of a claim: one that fails refutes it; one that cannot be tested leaves it untested."""
    verdicts = {first[0], second[0]}
    verdict = next((v for v in (FAILS, UNTESTABLE, UNRESOLVED) if v in verdicts), HOLDS)
    return verdict, f"{first[1]}; {second[1]}"


CONCLUSIONS = {
    "paper_table4": [
        Conclusion("L2&L1 tracks worse than L2 and L1 (higher MAPE)", lambda rows: _both(
            _less(rows, "mape", lambda k: k[2] == "l2", lambda k: k[2] == "l2_l1", "L2", "L2&L1"),
            _less(rows, "mape", lambda k: k[2] == "l1", lambda k: k[2] == "l2_l1", "L1", "L2&L1"))),
        Conclusion("the finer grid (dw 10, dt 7) tracks better than the coarsest (dw 15, dt 10)",
                   lambda rows: _less(rows, "mape", lambda k: k[:2] == (10, 7), lambda k: k[:2] == (15, 10),
                                      "dw10/dt7", "dw15/dt10")),
        Conclusion("the finer grid needs more training episodes than the coarsest",
                   lambda rows: _less(rows, "episodes", lambda k: k[:2] == (15, 10), lambda k: k[:2] == (10, 7),
                                      "dw15/dt10", "dw10/dt7")),
        Conclusion("L2 gives the highest FCR", lambda rows: _both(
            _less(rows, "fcr", lambda k: k[2] == "l2_l1", lambda k: k[2] == "l2", "L2&L1", "L2"),
            _less(rows, "fcr", lambda k: k[2] == "l1", lambda k: k[2] == "l2", "L1", "L2"))),
    ],
    "paper_table5": [
        Conclusion("lower alpha tracks better (alpha 0.1 vs 0.5, over all gamma)",
                   lambda rows: _less(rows, "mape", lambda k: k[0] == 0.1, lambda k: k[0] == 0.5,
                                      "alpha 0.1", "alpha 0.5")),
        Conclusion("higher gamma tracks better (gamma 1 vs 0.1, over both alpha)",
                   lambda rows: _less(rows, "mape", lambda k: k[1] == 1.0, lambda k: k[1] == 0.1,
                                      "gamma 1", "gamma 0.1")),
        Conclusion("the best row is alpha 0.1 with gamma 1", lambda rows: _best(rows, (0.1, 1.0))),
        Conclusion("lower alpha with higher gamma needs fewer episodes (alpha 0.1, gamma 1 vs alpha 0.5, gamma 0.1)",
                   lambda rows: _less(rows, "episodes", lambda k: k == (0.1, 1.0), lambda k: k == (0.5, 0.1),
                                      "a0.1/g1", "a0.5/g0.1")),
    ],
    "paper_table6": [
        Conclusion("longer exploration (t_eps 9000) needs fewer training episodes than 3000",
                   lambda rows: _less(rows, "episodes", lambda k: k[0] == 9000, lambda k: k[0] == 3000,
                                      "t_eps 9000", "t_eps 3000")),
        Conclusion("longer exploration tracks at least as well (MAPE at 9000 below 3000)",
                   lambda rows: _less(rows, "mape", lambda k: k[0] == 9000, lambda k: k[0] == 3000,
                                      "t_eps 9000", "t_eps 3000")),
    ],
}


def _best(rows: list[Row], key: tuple) -> tuple[str, str]:
    """Verdict on "row ``key`` tracks best": the lowest median MAPE over seeds, and a runner-up
    (or a better row) that the rank test of :func:`_less` cannot separate leaves it "not resolved"."""
    medians = {r.key: statistics.median(x for x in r.ours["mape"]["per_seed"] if x is not None) for r in rows}
    if key not in medians:
        return UNTESTABLE, f"No runs of {key}"
    best = min(medians, key=medians.get)
    evidence = f"lowest median MAPE at {best} ({medians[best]:.2f} %); {key}: {medians[key]:.2f} %"
    if best == key:
        others = [k for k in medians if k != key]
        runner_up = min(others, key=medians.get) if others else None
        if runner_up is None:
            return HOLDS, evidence
        verdict, _ = _less(rows, "mape", lambda k: k == key, lambda k: k == runner_up, "", "")
        evidence += f"; runner-up {runner_up} {medians[runner_up]:.2f} %"
        return (HOLDS if verdict == HOLDS else UNRESOLVED), evidence
    verdict, _ = _less(rows, "mape", lambda k: k == best, lambda k: k == key, "", "")
    return (FAILS if verdict == HOLDS else UNRESOLVED), evidence


def _fmt(x: float | None, column: str) -> str:
    if x is None:
        return "n/a"  # e.g. an FCR of fish that gained no weight
    if column == "episodes":
        return f"{x:.0f}"
    if column == "fcr":
        return f"{x:.3f}"
    return f"{x:.2f}"


def render(table: str, rows: list[Row], title: str) -> tuple[str, list[list[str]]]:
    keys = PAPER[table]["keys"]
    md = [f"# {title}", "", f"Mean +- std over seeds (n = {_seeds(rows)}); the paper's single run beside. "
          "The median MAPE over seeds shows when one failed seed dominates the mean.", ""]
    md.append("| " + " | ".join(keys) + " | " + " | ".join(f"{LABELS[c]}<br>ours / paper" for c in COLUMNS)
              + " | MAPE % median |")
    md.append("|" + "---|" * (len(keys) + len(COLUMNS) + 1))
    table_rows = []
    for r in rows:
        ours = [f"{_fmt(r.ours[c]['mean'], c)} +- {_fmt(r.ours[c]['std'], c)}" for c in COLUMNS]
        paper = [_fmt(r.paper[c], c) if r.paper else "-" for c in COLUMNS]
        median = statistics.median(r.ours["mape"]["per_seed"])
        md.append("| " + " | ".join(str(k) for k in r.key) + " | "
                  + " | ".join(f"{o} / {p}" for o, p in zip(ours, paper, strict=True)) + f" | {median:.2f} |")
        table_rows.append([str(k) for k in r.key]
                          + [_csv(r.ours[c]["mean"]) for c in COLUMNS]
                          + [_csv(r.ours[c]["std"]) for c in COLUMNS]
                          + [f"{r.paper[c]}" if r.paper else "" for c in COLUMNS])
    md += _baseline_table(keys, rows)
    md += ["", "## The paper's conclusions", ""]
    tested = [r for r in rows if r.system == PAPER_SYSTEM]
    others = sorted({r.system for r in rows} - {PAPER_SYSTEM})
    if others:
        md += [f"The paper's {_table_name(table)} is of {PAPER_SYSTEM}s; runs of "
               f"{', '.join(s + 's' for s in others)} have no paper value beside them and are left out here.", ""]
    for conclusion in CONCLUSIONS[table]:
        if tested:
            verdict, evidence = conclusion.test(tested)
        else:
            verdict, evidence = UNTESTABLE, f"No {PAPER_SYSTEM} runs below this directory"
        md.append(f"- **{verdict}**: {conclusion.text}. {evidence}.")
    header = (list(keys) + [f"{c}_mean" for c in COLUMNS] + [f"{c}_std" for c in COLUMNS]
              + [f"{c}_paper" for c in COLUMNS])
    return "\n".join(md) + "\n", [header] + table_rows


BASELINE_COLUMNS = ("oracle", "inverse", "inverse_continuous", "mpc", "table_search", "dp", "dp_fine", "feedback",
                    "farm_table", "constant")
GAPS = (("oracle", "oracle"), ("table_search", "best table"), ("dp", "DP"))  # the learner's gap to each


def _baseline_table(keys: tuple, rows: list[Row]) -> list[str]:
    """Markdown lines: MAPE of the learner beside each baseline, and its gap to the oracle, to the
    best table (table search) and to the table DP."""
    present = [b for b in BASELINE_COLUMNS if any(b in r.baselines for r in rows)]
    if not present:
        return []
    heads = {"oracle": "oracle", "inverse": "inverse", "inverse_continuous": "inverse (continuous)", "mpc": "MPC",
             "table_search": "best table", "dp": "DP", "dp_fine": "DP fine", "feedback": "feedback",
             "farm_table": "farm table (strawman)", "constant": "constant (strawman)"}
    md = ["", "## Baselines (MAPE %, same reference, system and reward)", "",
          "Gap = the learner's mean MAPE minus the baseline's, in percentage points. The best table is table "
          "search's (the best table of the learner's own grid found); the farm table and the constant ration "
          "are strawmen (the chart overfeeds under this model, a constant ration starves the young fish).", "",
          "| " + " | ".join(keys) + " | learner | " + " | ".join(heads[b] for b in present) + " | "
          + " | ".join(f"gap to {label}" for _, label in GAPS) + " |",
          "|" + "---|" * (len(keys) + len(present) + 1 + len(GAPS))]
    for r in rows:
        q = r.ours["mape"]["mean"]
        cells = [f"{r.baselines[b]['mape']:.2f}" if b in r.baselines else "-" for b in present]
        gaps = [f"{q - r.baselines[b]['mape']:+.2f}" if b in r.baselines else "-" for b, _ in GAPS]
        md.append("| " + " | ".join(map(_cell, r.key)) + f" | {q:.2f} +- {r.ours['mape']['std']:.2f} | "
                  + " | ".join(cells) + " | " + " | ".join(gaps) + " |")
    return md


def _csv(x: float | None) -> str:
    return "" if x is None else f"{x:.6g}"


def _seeds(rows: list[Row]) -> str:
    counts = sorted({len(r.ours["mape"]["per_seed"]) for r in rows})
    return ", ".join(map(str, counts)) or "0"


def _table_name(table: str) -> str:
    return "Table " + table.removeprefix("paper_table")


def detect_table(found: list[tuple[dict, dict]]) -> str | None:
    """The paper table these runs reproduce (all of one ``paper_table*`` experiment), else None."""
    names = {s.get("experiment") for s, _ in found}
    return next(iter(names)) if len(names) == 1 and next(iter(names)) in PAPER else None


# The paper table whose row a single run of an experiment is set beside.
# Fig. 6's tank run is one of Table 4's settings; the cage experiment (Fig. 5) has no numbers.
_PAPER_ROW_OF = {"paper_table4": "paper_table4", "paper_fig6_tank": "paper_table4",
                 "paper_table5": "paper_table5", "paper_table6": "paper_table6"}


def paper_comparison(settings: dict, summary: dict) -> str | None:
    """One line: our mean metrics beside the paper's row, for a run of the matching paper
    experiment (``+experiment=paper_*`` on its system and the paper's reference curve); None for
    any other run, which the paper has no numbers for."""
    experiment = settings.get("experiment")
    if settings.get("reference", "thailand") != "thailand":  # the user's own growth curve
        return None
    ours = ", ".join(f"{LABELS[c]} {_fmt(summary[c]['mean'], 'mape')}" for c in ("mape", "final_weight", "fcr"))
    if experiment == "paper_fig5_cage" and settings["system"] == "cage":
        return f"ours: {ours}. The paper reports no numbers for its cage experiment (Fig. 5 only)."
    table = _PAPER_ROW_OF.get(experiment)
    if table is None or settings["system"] != PAPER_SYSTEM:
        return None
    keys = PAPER[table]["keys"]
    key = tuple(_norm(_key_of(settings, k)) for k in keys)
    where = ", ".join(f"{k} {v}" for k, v in zip(keys, key, strict=True))
    paper = {tuple(_norm(v) for v in k): vals for k, vals in PAPER[table]["rows"]}.get(key)
    if paper is None:
        return f"ours: {ours}. The paper's {_table_name(table)} has no row for {where}."
    theirs = dict(zip(COLUMNS, paper, strict=True))
    return (f"ours: {ours}; paper {_table_name(table)} ({where}): "
            f"MAPE % {theirs['mape']}, final g {theirs['final_weight']}, FCR {theirs['fcr']}.")


# -- a report of any runs (not a paper table): one row per run, keyed by what differs --------------

_NOT_SETTINGS = ("timing", "provenance", "config", "path")  # recorded beside the settings, not settings


def _flat(tree, prefix: str = "") -> dict:
    if not isinstance(tree, dict):
        return {prefix: tree}
    out = {}
    for k, v in tree.items():
        out.update(_flat(v, f"{prefix}{k}."))
    return {k.rstrip("."): v for k, v in out.items()}


def _run_settings(metrics: dict) -> dict:
    """A run's settings as flat ``key.path -> value``: the configuration as the user wrote it
    (``settings.config``, when recorded) with the grid point's values applied."""
    settings = metrics["settings"]
    given = settings.get("config")
    if given is None:
        given = {k: v for k, v in settings.items() if k not in _NOT_SETTINGS}
    flat = {k: v for k, v in _flat(given).items() if k != "grid" and not k.startswith("grid.")}
    flat.update(metrics.get("point") or {})
    return flat


def run_rows(root: Path, found: list[tuple[dict, dict]]) -> tuple[tuple, list[Row]]:
    """One row per run below ``root``, keyed by its directory and the settings that differ between runs."""
    flats = [_run_settings(m) for _, m in found]
    names = sorted({k for f in flats for k in f})
    varying = tuple(k for k in names if len({json.dumps(f.get(k), sort_keys=True) for f in flats}) > 1)
    rows = []
    for (settings, metrics), flat in zip(found, flats, strict=True):
        where = str(Path(metrics["path"]).relative_to(root)) if metrics.get("path") else "?"
        rows.append(Row((where, *(flat.get(k) for k in varying)), {c: metrics[c] for c in COLUMNS}, None,
                        metrics.get("baselines", {}), settings.get("system", "?")))
    return ("run", *varying), rows


def render_runs(keys: tuple, rows: list[Row], title: str) -> tuple[str, list[list[str]]]:
    """Markdown and CSV of runs that are not a paper table: our metrics, no paper column."""
    md = [f"# {title}", "", f"Mean +- std over seeds (n = {_seeds(rows)}), one row per run"
          + (", keyed by the settings that differ between them." if len(keys) > 1 else ".")
          + " These runs are not one of the paper's Tables 4-6, so no paper value stands beside them and no "
          "conclusion of the paper is checked (`--table` sets tank runs of a paper table's settings beside it).", ""]
    md.append("| " + " | ".join(keys) + " | " + " | ".join(LABELS[c] for c in COLUMNS) + " | MAPE % median |")
    md.append("|" + "---|" * (len(keys) + len(COLUMNS) + 1))
    table_rows = []
    for r in rows:
        ours = [f"{_fmt(r.ours[c]['mean'], c)} +- {_fmt(r.ours[c]['std'], c)}" for c in COLUMNS]
        median = statistics.median(x for x in r.ours["mape"]["per_seed"] if x is not None)
        md.append("| " + " | ".join(map(_cell, r.key)) + " | " + " | ".join(ours) + f" | {median:.2f} |")
        table_rows.append([_cell(k) for k in r.key] + [_csv(r.ours[c]["mean"]) for c in COLUMNS]
                          + [_csv(r.ours[c]["std"]) for c in COLUMNS])
    md += _baseline_table(keys, rows)
    header = list(keys) + [f"{c}_mean" for c in COLUMNS] + [f"{c}_std" for c in COLUMNS]
    return "\n".join(md) + "\n", [header] + table_rows


def _cell(value) -> str:
    if value is None:
        return "-"
    return value if isinstance(value, str) else json.dumps(value)


def write_report(root: Path, table: str | None = None) -> Path:
    """Write report.md and report.csv into ``root``; return the markdown path.

    ``table`` (default: from the runs' experiment) sets the runs beside a paper table; runs
    that are no paper table get one row each, keyed by the settings that differ between them.
    """
    root = Path(root)
    found = collect(root)
    if not found:
        raise ValueError(f"no metrics.json below {str(root)!r}")
    if table is not None and table not in PAPER:
        raise ValueError(f"unknown table {table!r}; allowed: {sorted(PAPER)}")
    table = table or detect_table(found)
    if table is None:
        keys, rows = run_rows(root, found)
        md, csv_rows = render_runs(keys, rows, f"runs below {root}")
    else:
        rows = build_rows(table, found)
        md, csv_rows = render(table, rows, f"{table} ({root})")
    (root / "report.md").write_text(md)
    with (root / "report.csv").open("w", newline="") as handle:
        csv.writer(handle).writerows(csv_rows)
    return root / "report.md"
