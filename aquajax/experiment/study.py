"""The study's library: experiments expanded into jobs, jobs that differ only in numbers trained in
one call (a run repeated in several jobs trained once), and the baselines shared between jobs
computed once per distinct problem (``aquajax-study``, :mod:`aquajax.commands.study`)."""

from __future__ import annotations

import logging
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from aquajax import config
from aquajax.baselines import suite
from aquajax.tabular import discretise
from aquajax.training import runner, train

log = logging.getLogger("aquajax")

PAPER_STUDY = ("paper_table4", "paper_table5", "paper_table6", "paper_fig5_cage", "paper_fig6_tank")


GRID_BASELINES = ("dp", "table_search")  # the baselines that read the learner's grid and discount


class Job(NamedTuple):
    experiment: str
    overrides: tuple[str, ...]  # the overrides that give this job's configuration
    subdir: str  # "" for a single job, else its sweep subdirectory
    cfg: object  # DictConfig
    setup: config.Setup


def expand(experiment: str, mdp: str, overrides: list[str]) -> list[tuple[list[str], str]]:
    """The jobs of an experiment: (overrides, sweep subdirectory) for every combination of its
    ``hydra.sweeper.params`` (one job with subdirectory "" if it has none), as ``aquajax-train -m``
    expands them (:func:`aquajax.config.sweep_jobs`: Hydra's override grammar, ``a,b``,
    ``range(...)``, ``choice(...)``); an override for every job that sets a swept key replaces
    the sweep's values of it."""
    from hydra import compose, initialize_config_dir

    base = [f"+experiment={experiment}", f"mdp={mdp}", *overrides]
    config.check_overrides(base, sweeps=False)
    with initialize_config_dir(config_dir=str(config.conf_dir()), version_base="1.3"):
        cfg = compose(config_name="config", overrides=base, return_hydra_config=True)
        sweep = dict(cfg.hydra.sweeper.get("params") or {})
        if not sweep:
            return [(base, "")]
        return [(job, str(compose(config_name="config", overrides=job, return_hydra_config=True).hydra.sweep.subdir))
                for job in config.sweep_jobs(sweep, base)]


def training_key(setup: config.Setup):
    """What jobs must share to train in one call: everything of the static settings but the grid,
    and the shapes of every parameter leaf."""
    shapes = tuple(np.shape(x) for x in jax.tree_util.tree_leaves(setup.params))
    return setup.static._replace(grid=None), shapes, setup.q_init_from


def train_together(jobs: list[Job], progress: bool = True):
    """Train the jobs' batches in one call on a table padded to their largest grid.

    Returns, per job, (params, points, FitResult of its runs), and the call's FitResult."""
    batches = [config.batch(job.setup) for job in jobs]
    n_states = max(job.setup.static.grid.n_states for job in jobs)
    params = [p._replace(grid=discretise.as_params(job.setup.static.grid, len(k)), q0=_padded_tables(p.q0, n_states))
              for job, (p, k, _) in zip(jobs, batches, strict=True)]
    joined = jax.tree_util.tree_map(lambda *x: jnp.concatenate(x), *params)
    keys = jnp.concatenate([k for _, k, _ in batches])
    distinct, of_run = distinct_runs(joined, keys)
    static = jobs[0].setup.static._replace(n_states=n_states)
    log.info(f"[aquajax] training {len(distinct)} distinct runs ({len(keys)} with the repeats) of {len(jobs)} jobs "
             f"in one call ({static.env.system}, {n_states} states x {static.env.n_actions} actions per table)")
    pick = jnp.asarray(distinct)
    result = runner.fit(static, jax.tree_util.tree_map(lambda x: x[pick], joined), keys[pick], progress=progress,
                        processes=runner.process_count(len(distinct)))
    out, start = [], 0
    for p, (_, k, points) in zip(params, batches, strict=True):
        rows = of_run[start:start + len(k)]
        start += len(k)
        part = result._replace(state=runner.select_runs(result.state, jnp.asarray(rows)),
                               policy_changes=result.policy_changes[rows], env_steps=result.env_steps[rows])
        out.append((p._replace(grid=None), points, part))
    return out, result


def _padded_tables(q0: jax.Array | None, n_states: int) -> jax.Array | None:
    """Warm-start tables (R, S, A) padded with zero rows to ``n_states`` (the batch's largest grid)."""
    return None if q0 is None else jnp.pad(q0, ((0, 0), (0, n_states - q0.shape[1]), (0, 0)))


def distinct_runs(params: train.TrainParams, keys: jax.Array) -> tuple[np.ndarray, np.ndarray]:
    """The runs of a batch that differ in some parameter or PRNG key: (indices of the distinct
    runs, in batch order; for every run, the position of its twin among them). A run's result
    depends on nothing else, so a repeated run (e.g. the same seed and settings in two tables)
    trains once."""
    leaves = [np.asarray(x) for x in jax.tree_util.tree_leaves((params, keys))]
    seen: dict[bytes, int] = {}
    first, of_run = [], []
    for r in range(len(keys)):
        run = _row_bytes(leaves, r)
        if run not in seen:
            seen[run] = len(first)
            first.append(r)
        of_run.append(seen[run])
    return np.array(first), np.array(of_run)


def _row_bytes(leaves: list, i: int) -> bytes:
    """Entry ``i`` of every leaf (arrays with a leading run or point axis), as one byte string."""
    return b"".join(np.ascontiguousarray(np.asarray(x)[i]).tobytes() for x in leaves)


def _point_key(params: train.TrainParams, i: int, with_gamma: bool) -> bytes:
    return _row_bytes(jax.tree_util.tree_leaves((params.env, params.agent.gamma if with_gamma else None)), i)


def shared_baselines(jobs: list[Job]) -> list[dict[str, suite.Result]]:
    """Each job's baselines (name -> Result over its points), each distinct problem solved once.

    The calls (one per baseline and, for the table DP and table search, per grid; the table search
    in its DP's call, which it starts from) are shared over the runner's pinned processes (one per
    core on a CPU, :func:`aquajax.training.runner.map_in_processes`), the grid-free baselines (one
    large problem each) first. They do not depend on training."""
    first = [jax.tree_util.tree_map(lambda x, n=job.setup.seeds: x[::n], config.batch(job.setup)[0])
             for job in jobs]
    tasks = _baseline_tasks(jobs, first)
    order = sorted(range(len(tasks)), key=lambda k: tasks[k][1] is not None)  # one large problem each first
    problems = [_task_problem(jobs, first, tasks[k]) for k in order]
    solved = runner.map_in_processes(_solve, problems, runner.process_count(len(problems)))
    return _results_per_job(jobs, tasks, [solved[order.index(k)] for k in range(len(tasks))])


def _baseline_problems(jobs: list[Job], first: list, name: str) -> dict:
    """Baseline ``name``'s distinct problems, per grid (None for a baseline that reads none):
    grid -> [[(job, point) sharing one problem], ...], in order of first use. ``first``: each
    job's TrainParams of its first seed's points."""
    uses_grid = name in GRID_BASELINES
    problems: dict = {}  # (grid, point key) -> [(job, point)]
    for j, (job, p) in enumerate(zip(jobs, first, strict=True)):
        if name in job.setup.baselines.names:
            grid = job.setup.static.grid if uses_grid else None
            for i in range(np.shape(p.agent.gamma)[0]):
                problems.setdefault((grid, _point_key(p, i, uses_grid)), []).append((j, i))
    by_grid: dict = {}
    for (grid, _), users in problems.items():
        by_grid.setdefault(grid, []).append(users)
    return by_grid


def _baseline_tasks(jobs: list[Job], first: list) -> list[tuple]:
    """The baseline calls: (names, grid or None, groups), ``groups`` the distinct problems of
    :func:`_baseline_problems`; the table search joins the table DP's call when their problems
    are the same (one call, the DP solved once)."""
    tasks = []  # (names, grid or None, [[(job, point) sharing one problem], ...])
    for name in dict.fromkeys(n for job in jobs for n in job.setup.baselines.names):
        for grid, groups in _baseline_problems(jobs, first, name).items():
            same = [k for k, (_, g, other) in enumerate(tasks) if g == grid and grid is not None and other == groups]
            if same:  # the table search of the table DP's problems: one call, the DP solved once
                names, _, _ = tasks[same[0]]
                tasks[same[0]] = (names + (name,), grid, groups)
            else:
                tasks.append(((name,), grid, groups))
    return tasks


def _task_problem(jobs: list[Job], first: list, task: tuple) -> tuple:
    """The arguments of :func:`aquajax.baselines.suite.run` for one call of :func:`_baseline_tasks`:
    one point of each of its distinct problems (the first user's), in the order of its groups, on the host."""
    names, grid, groups = task
    setup, static = jobs[groups[0][0][0]].setup, jobs[groups[0][0][0]].setup.static
    pick = [users[0] for users in groups]
    env_params = jax.tree_util.tree_map(lambda *x: np.stack([np.asarray(v) for v in x]), *[
        jax.tree_util.tree_map(lambda x, i=i: x[i], first[j].env) for j, i in pick])
    gamma = np.stack([np.asarray(first[j].agent.gamma[i]) for j, i in pick])
    return (setup.baselines._replace(names=names), env_params, gamma, static.env, grid or static.grid,
            static.episode_end, static.max_steps)


def _solve(problem: tuple) -> dict[str, suite.Result]:
    """:func:`aquajax.baselines.suite.run` of one call's problem; its results on the host."""
    options, env_params, gamma, *rest = problem
    results = suite.run(options, jax.tree_util.tree_map(jnp.asarray, env_params), jnp.asarray(gamma), *rest)
    for name, result in results.items():
        log.info(f"[aquajax] baseline {name}: {len(gamma)} distinct problems in {result.seconds:.1f} s")
    return jax.tree_util.tree_map(lambda x: np.asarray(x) if isinstance(x, jax.Array) else x, results)


def _rows(result: suite.Result, take: np.ndarray) -> suite.Result:
    """``result`` (one row per distinct problem) at the rows ``take``; ``seconds`` unchanged."""
    pick = lambda x: np.asarray(x)[take]  # noqa: E731
    return suite.Result(
        rollout=jax.tree_util.tree_map(pick, result.rollout),
        metrics={k: pick(v) for k, v in result.metrics.items()},
        objective=pick(result.objective), seconds=result.seconds,
        extra={k: pick(v) for k, v in result.extra.items()})


def _results_per_job(jobs: list[Job], tasks: list[tuple], solved: list) -> list[dict[str, suite.Result]]:
    """Each job's baselines (name -> Result over its points, in point order, names in the job's
    order) from the calls' results ``solved`` (one per task, a row per distinct problem)."""
    found: list[dict] = [{} for _ in jobs]
    for (names, _, groups), results in zip(tasks, solved, strict=True):
        for name in names:
            for u, users in enumerate(groups):
                for j, i in users:
                    found[j].setdefault(name, []).append((i, u, results[name]))
    out = []
    for j, per_name in enumerate(found):
        job_results = {}
        for name, entries in per_name.items():
            entries.sort(key=lambda e: e[0])
            job_results[name] = _rows(entries[0][2], np.array([u for _, u, _ in entries]))
        out.append({name: job_results[name] for name in jobs[j].setup.baselines.names if name in job_results})
    return out
