"""Every policy on every versioned task (:mod:`aquajax.experiment.tasks`), a cell each, written once.

A cell is one (task, policy): the median and 5-95 % range of MAPE over the task's systems, the
median feed and FCR, the share within 5 % of the target final weight, and the seconds it took.
A learner's cell trains ``seeds`` runs with the task's ``train`` overrides and judges their
tables (the deep learner, ``ppo``: their networks), pooled (on farms: farm i uses seed i mod
seeds); ``<learner>+shield`` is the same policies inside the shield (computed with it); on a
farms task ``<learner>+replan`` (and ``+replan+shield``) are its tables re-solved on each farm's
refitted model between :data:`REPLAN_SEASONS` seasons, the last judged, ``+online`` and ``+dyna``
(each also ``+shield``) its tables learning at each weighing over those seasons. The
yardsticks (every baseline on a ``cages`` task; MPC, recalibrated MPC, the chart with
weighings, the inverses and the fine DP on a ``farms`` task) are solved on the task's nominal
model. A cell already written for the same task version, aquajax version and settings is read
back, not recomputed, so adding a learner computes only its cells.
"""

from __future__ import annotations

import importlib.metadata
import json
import time
from pathlib import Path
from typing import NamedTuple

import numpy as np

from aquajax import config, learners
from aquajax.baselines import suite
from aquajax.experiment import pipeline, robustness, tasks

FARM_YARDSTICKS = ("mpc", "mpc_recalibrated", "feedback", "inverse", "inverse_recalibrated", "inverse_bias", "dp_fine")
SHIELDED = "+shield"  # a learner's tables inside the shield: "<learner>+shield"
# On farms, a tabular learner's tables going on from season to season: re-solved on each farm's refitted
# model between seasons, or learning at each weighing by Q-learning (online) or by Dyna backups on the model.
REPLANNED, ONLINE, DYNA = "+replan", "+online", "+dyna"
REPLAN_SEASONS = 3  # the seasons a farms cell runs (the last judged, on the same weighings as every cell's)
# A learner's policies, by suffix: the seasons strategy (aquajax.farm.seasons) that judges each on farms.
FARM_STRATEGIES = {"": "table", SHIELDED: "table_shield", REPLANNED: "table_replan",
                   REPLANNED + SHIELDED: "table_replan_shield", ONLINE: "table_online",
                   ONLINE + SHIELDED: "table_online_shield", DYNA: "table_dyna", DYNA + SHIELDED: "table_dyna_shield"}


class Settings(NamedTuple):
    seeds: int = 4  # runs each learner trains per task
    episodes: int | None = None  # train.episodes of every learner (None: the task's)
    mpc_systems: int = 16  # cages or farms MPC runs on (the first ones)


def learner_names() -> tuple[str, ...]:
    """The learners, tabular and deep (each a cell, and its shielded policies another)."""
    return (*learners.NAMES, *learners.DEEP)


def yardsticks(task: tasks.Task) -> tuple[str, ...]:
    return suite.NAMES if task.judge["kind"] == "cages" else FARM_YARDSTICKS


def suffixes(task: tasks.Task, learner: str) -> tuple[str, ...]:
    """The policies of ``learner`` on ``task``'s board, as suffixes of its name: alone and shielded;
    on farms, a tabular learner's tables going on from season to season too (replanned, online, Dyna)."""
    if task.judge["kind"] == "farms" and learner not in learners.DEEP:
        return tuple(FARM_STRATEGIES)
    return ("", SHIELDED)


def policies(task: tasks.Task) -> tuple[str, ...]:
    """Every policy of ``task``'s leaderboard, learners first."""
    return (*(name + x for name in learner_names() for x in suffixes(task, name)), *yardsticks(task))


def cell_path(out: Path, task: tasks.Task, policy: str) -> Path:
    return Path(out) / "cells" / f"{task.name}@{task.version}" / f"{policy}.json"


def _key(task: tasks.Task, settings: Settings) -> dict:
    """What a cell's figures depend on besides its policy: reused only if all are equal."""
    return {"task": task.name, "task_version": task.version, "task_hash": tasks.content_hash(task),
            "aquajax": importlib.metadata.version("aquajax"), "settings": settings._asdict()}


def _setup(task: tasks.Task, learner: str, settings: Settings) -> config.Setup:
    tables = learner not in learners.DEEP  # a deep learner's length is its own (learner.rejax.total_timesteps)
    extra = [f"train.episodes={settings.episodes}"] if settings.episodes is not None and tables else []
    return config.resolve(config.compose([*task.train, f"learner={learner}", f"train.seeds={settings.seeds}",
                                          "baselines=[]", "output.progress=false", *extra]))


def _row(outcome: robustness.Outcome, target: float, seconds: float) -> dict:
    row = robustness.summarise(outcome, target)
    return {"mape": {k: row["mape"][k] for k in ("p5", "p50", "p95")}, "feed_g": row["total_food"]["p50"],
            "fcr": None if row["fcr"] is None else row["fcr"]["p50"], "within_5pct": row["share_within_5pct"],
            "systems": outcome.cages, "seconds": seconds}


def _pooled(outcomes: dict, prefix: str) -> robustness.Outcome:
    """The outcomes of every ``<prefix>_seed<i>`` row as one (their systems side by side)."""
    rows = [o for name, o in outcomes.items() if robustness.family(name) == prefix]
    metrics = {k: np.concatenate([o.metrics[k] for o in rows]) for k in rows[0].metrics}
    return robustness.Outcome(metrics, sum(o.seconds for o in rows), sum(o.cages for o in rows))


def _trained(setup: config.Setup):
    """A learner's policies trained on ``setup``: (seeds, S, A) tables, or a deep learner's
    :class:`aquajax.experiment.deeprun.Policies`."""
    if setup.deep is not None:
        from aquajax.experiment import deeprun

        return deeprun.run(setup, progress=False)[2]
    (result,), _ = pipeline.run(setup, progress=False)
    return np.asarray(result.q)


def _judged(task: tasks.Task, setup: config.Setup, learnt, names: tuple[str, ...], own: tuple[str, ...],
            settings: Settings) -> dict[str, tuple[robustness.Outcome, float]]:
    """(outcome, target) of the learnt policies ``own`` (suffixes of :func:`suffixes`; "" alone):
    tables (seeds, S, A), none if (0, S, A), or a deep learner's networks; and of the yardsticks
    ``names`` on ``task``'s systems."""
    from aquajax.farm import seasons

    deep = setup.deep is not None
    judge = task.judge
    scenario = config.scenario(judge.get("disturbance", "none"), judge.get("scenario") or {})
    target = float(np.asarray(setup.params.env.w_ref)[setup.static.env.horizon])
    if judge["kind"] == "cages":
        mpc = settings.mpc_systems if "mpc" in names else 0
        fns = robustness.policies(setup, learnt, setup.baselines._replace(names=names),
                                  robustness.Shield() if SHIELDED in own else None)
        outcomes, _ = robustness.evaluate_policies(setup, fns, scenario, judge["cages"], judge["seed"],
                                                   min(mpc, judge["cages"]))
        found = {name: o for name, o in outcomes.items() if robustness.family(name) is None}
        if deep or len(learnt):
            prefix = setup.learner if deep else "q"
            found[""] = _pooled(outcomes, prefix)
            if SHIELDED in own:
                found[SHIELDED] = _pooled(outcomes, prefix + robustness.SHIELD_SUFFIX)
        return {name: (o, target) for name, o in found.items()}
    by_suffix = dict(zip(("", SHIELDED), seasons.NETWORKS, strict=True)) if deep else FARM_STRATEGIES
    rename = {by_suffix[x]: x for x in own}
    fields = {k: judge[k] for k in ("farms", "every", "n_weighed", "cv", "seed", "truth") if k in judge}
    options = seasons.Options(**fields, strategies=(*rename, *names), mpc_farms=settings.mpc_systems,
                              seasons=REPLAN_SEASONS)  # the others run the last season alone, on the same weighings
    if not deep and not len(learnt):
        learnt = np.zeros((1, *learnt.shape[1:]), np.float32)
    found, _ = seasons.simulate(setup, learnt, scenario, options)
    return {rename.get(name, name): (result.outcome, target) for name, result in found.items()}


def _read(out: Path, task: tasks.Task, policy: str, key: dict) -> dict | None:
    """The cell of ``policy`` written for ``key``, or None."""
    path = cell_path(out, task, policy)
    if path.is_file():
        cell = json.loads(path.read_text())
        return cell if cell["key"] == key else None
    return None


def jobs(task: tasks.Task, wanted: tuple[str, ...], out: Path, settings: Settings | None = None
         ) -> tuple[tuple[str, ...], ...]:
    """The cells of ``wanted`` not yet written for their key, grouped as they are computed: each
    learner's (trained once) and the yardsticks' (solved together); independent jobs."""
    key = _key(task, Settings() if settings is None else settings)
    missing = [p for p in wanted if _read(out, task, p, key) is None]
    groups = [tuple(learner + x for x in suffixes(task, learner) if learner + x in missing)
              for learner in learner_names()]
    groups.append(tuple(p for p in yardsticks(task) if p in missing))
    return tuple(group for group in groups if group)


def _computed(task: tasks.Task, group: tuple[str, ...], settings: Settings, log) -> dict[str, dict]:
    """Policy -> row of one job of :func:`jobs`: a learner trained and its policies judged, or the
    yardsticks solved and judged."""
    learner = group[0].partition("+")[0]
    if learner not in learner_names():
        log(f"[aquajax] leaderboard: {task.name} v{task.version}: the yardsticks {','.join(group)}")
        setup = _setup(task, learner_names()[0], settings)
        q = np.zeros((0, setup.static.grid.n_states, setup.static.env.n_actions), np.float32)
        return {name: _row(outcome, target, outcome.seconds)
                for name, (outcome, target) in _judged(task, setup, q, group, (), settings).items()}
    log(f"[aquajax] leaderboard: {task.name} v{task.version}: training {learner} ({settings.seeds} seeds)")
    t0 = time.perf_counter()
    setup = _setup(task, learner, settings)
    learnt = _trained(setup)
    trained = time.perf_counter() - t0
    own = tuple(policy.removeprefix(learner) for policy in group)
    judged = _judged(task, setup, learnt, (), own, settings)
    return {learner + x: _row(judged[x][0], judged[x][1], trained + judged[x][0].seconds) for x in own}


def compute(task: tasks.Task, wanted: tuple[str, ...], out: Path, settings: Settings | None = None,
            log=print) -> dict[str, dict]:
    """Policy -> cell of every policy of ``wanted`` on ``task``: read back where written for the
    same key, else computed job by job (:func:`jobs`) and written."""
    settings = Settings() if settings is None else settings
    key = _key(task, settings)
    for group in jobs(task, wanted, out, settings):
        for policy, row in _computed(task, group, settings, log).items():
            path = cell_path(out, task, policy)
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_text(json.dumps({"key": key, "policy": policy, **row}, indent=2) + "\n")
    return {policy: _read(out, task, policy, key) for policy in wanted}


def markdown(board: dict[str, dict[str, dict]]) -> str:
    """``leaderboard.md``'s tables: per task, its policies by median MAPE."""
    lines = []
    for name, cells in board.items():
        task = tasks.load(name)
        lines += [f"### `{name}` (version {task.version}): {task.description}", "",
                  "| policy | MAPE % median (5-95 %) | feed g | FCR | within 5 % | systems | s |",
                  "|---|---|---|---|---|---|---|"]
        for policy, c in sorted(cells.items(), key=lambda kv: kv[1]["mape"]["p50"]):
            m, fcr = c["mape"], "" if c["fcr"] is None else f"{c['fcr']:.3f}"
            lines.append(f"| {policy} | {m['p50']:.2f} ({m['p5']:.2f}-{m['p95']:.2f}) | {c['feed_g']:.0f} | {fcr} | "
                         f"{100 * c['within_5pct']:.0f} % | {c['systems']} | {c['seconds']:.1f} |")
        lines.append("")
    return "\n".join(lines)
