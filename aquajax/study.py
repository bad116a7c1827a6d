"""``aquajax-study``: several experiments of one MDP preset, trained in as few compiled calls as possible.

    aquajax-study tracking                                  # the paper's study: Tables 4-6, Figs. 5-6
    aquajax-study literal --experiments paper_table4,paper_fig6_tank
    aquajax-study tracking -- train.episodes=2000 baselines=[]   # overrides for every job

Every experiment config (``conf/experiment/``) expands into its jobs (one per combination of
its Hydra sweeper values, e.g. Table 4's dw x dt), exactly as ``aquajax-train
+experiment=<name> mdp=<preset>`` would run them. Jobs whose training differs only in numbers
(hyperparameters, rewards, and the discretisation: dw, dt and the weight grid's edges, on
tables padded to the largest grid) train in one call: for the paper's study, all 240 tank
runs of Tables 4-6 and Fig. 6 in one, the cage figure in another. A run repeated in several
jobs (the same settings and seed, e.g. Table 4's dw10_dt7 L2 point, which is also Fig. 6 and
a row of Table 5) trains once: the tank call trains 210 distinct runs under mdp=tracking, 220
under literal and authors_code. A run's result is the one it would have alone (tested). The
baselines that do not read the learner's grid or discount (oracle, MPC, fine DP, farm table,
constant ration) are computed once per distinct system and reward; the table DP and table
search once per distinct grid, system, reward and discount. Training takes every core (one
pinned process per core, :mod:`aquajax.runner`); the baselines and each group's outputs are
computed on a second thread beside it, and several presets (``aquajax-study tracking literal``)
train back to back.

Outputs are those of ``aquajax-train``, in the same places:
``<results>/<experiment>/<preset>/<date>_<time>[/<job>]/`` with ``latest`` pointing at the
newest, so ``aquajax-report`` and ``scripts/repro_summary.py`` read them as they are.
"""

from __future__ import annotations

import argparse
import logging
import sys
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import NamedTuple

import jax
import jax.numpy as jnp
import matplotlib
import numpy as np
from omegaconf import OmegaConf

from aquajax import config, devices, discretise, pipeline, provenance, runner, train
from aquajax.baselines import suite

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
    in its DP's call, which it starts from) run on all local devices at once, one thread per
    device, each taking the next call left. They do not depend on training."""
    first = [jax.tree_util.tree_map(lambda x, n=job.setup.seeds: x[::n], config.batch(job.setup)[0])
             for job in jobs]
    tasks = _baseline_tasks(jobs, first)
    solved = _on_devices(tasks, lambda task, device: _solve_task(jobs, first, task, device))
    return _results_per_job(jobs, tasks, solved)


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


def _solve_task(jobs: list[Job], first: list, task: tuple, device) -> dict[str, suite.Result]:
    """One call of :func:`_baseline_tasks` on ``device``: name -> Result over one point of each
    of its distinct problems (the first user's), in the order of its groups."""
    names, grid, groups = task
    setup, static = jobs[groups[0][0][0]].setup, jobs[groups[0][0][0]].setup.static
    pick = [users[0] for users in groups]
    with jax.default_device(device):
        env_params = jax.tree_util.tree_map(lambda *x: jnp.stack(x), *[
            jax.tree_util.tree_map(lambda x, i=i: x[i], first[j].env) for j, i in pick])
        gamma = jnp.stack([first[j].agent.gamma[i] for j, i in pick])
        results = suite.run(setup.baselines._replace(names=names), env_params, gamma, static.env,
                            grid or static.grid, static.episode_end, static.max_steps)
    for name, result in results.items():
        log.info(f"[aquajax] baseline {name}: {len(pick)} distinct problems in {result.seconds:.1f} s")
    return results


def _on_devices(tasks: list[tuple], solve) -> list:
    """``solve(task, device)`` of every task, in task order, on all local devices at once: each
    device's thread takes the next unsolved task, the grid-free baselines (one large problem
    each) first, so that the devices finish together."""
    devices = jax.local_devices()
    waiting = sorted(range(len(tasks)), key=lambda k: tasks[k][1] is not None)
    lock, solved = threading.Lock(), [None] * len(tasks)

    def work(device):
        while True:
            with lock:
                if not waiting:
                    return
                k = waiting.pop(0)
            solved[k] = solve(tasks[k], device)

    with ThreadPoolExecutor(max_workers=len(devices)) as pool:
        list(pool.map(work, devices))
    return solved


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


def run(mdp: str, experiments: list[str], overrides: list[str], results_dir: Path, progress: bool = True) -> None:
    """Train, evaluate and write every job of ``experiments`` under preset ``mdp``."""
    run_presets([mdp], experiments, overrides, results_dir, progress)


def run_presets(mdps: list[str], experiments: list[str], overrides: list[str], results_dir: Path,
                progress: bool = True) -> None:
    """:func:`run` for each preset of ``mdps``, their trainings back to back.

    Training takes every core; the rest (baselines, which do not depend on training, and each
    group's evaluation and outputs, mostly single-threaded) runs on a second thread meanwhile, in
    order: a preset's baselines once its jobs are known, a group's outputs once it has trained. A
    failed task stops the study before the next training. A preset's ``latest`` links move once
    all its outputs are written."""
    with ThreadPoolExecutor(max_workers=1) as background:
        pending = []
        for mdp in mdps:
            t0, stamp = time.perf_counter(), time.strftime("%Y-%m-%d_%H-%M-%S")
            groups: dict = {}
            for job in _jobs(mdp, experiments, overrides):
                groups.setdefault(training_key(job.setup), []).append(job)
            extra = {"provenance": provenance.collect()}
            baselines = {key: background.submit(shared_baselines, group) for key, group in groups.items()}
            for key, group in groups.items():
                _raise_failed(pending)
                trained, whole = train_together(group, progress)
                pending.append(background.submit(_write_group, group, trained, whole, baselines[key],
                                                 results_dir, mdp, stamp, extra))
            pending.append(background.submit(_link_latest, experiments, results_dir, mdp, stamp, t0))
        for future in pending:
            future.result()


def _jobs(mdp: str, experiments: list[str], overrides: list[str]) -> list[Job]:
    jobs = []
    for experiment in experiments:
        for job_overrides, subdir in expand(experiment, mdp, overrides):
            cfg = config.compose(job_overrides)
            setup = config.resolve(cfg)
            if setup.deep is not None:
                raise ValueError(f"learner={setup.learner}: aquajax-study trains tables together; a deep learner "
                                 f"trains with aquajax-train learner={setup.learner}")
            jobs.append(Job(experiment, tuple(job_overrides), subdir, cfg, setup))
    return jobs


def _raise_failed(futures: list) -> None:
    """Raise the error of the first of ``futures`` that is done and failed."""
    for future in futures:
        if future.done():
            future.result()


def _link_latest(experiments: list[str], results_dir: Path, mdp: str, stamp: str, t0: float) -> None:
    for experiment in experiments:
        link = results_dir / experiment / mdp / "latest"
        tmp = link.with_name(".latest.study")
        tmp.unlink(missing_ok=True)
        tmp.symlink_to(stamp)
        tmp.replace(link)
    log.info(f"[aquajax] study mdp={mdp} done in {time.perf_counter() - t0:.0f} s")


def _write_group(group: list[Job], trained: list, whole: runner.FitResult, baselines, results_dir: Path,
                 mdp: str, stamp: str, extra: dict) -> None:
    """Evaluate and write the outputs of a group's jobs (trained together in ``whole``; ``baselines``:
    the future of their :func:`shared_baselines`), each in
    ``<results_dir>/<experiment>/<mdp>/<stamp>/<job's sweep subdirectory>``."""
    from aquajax import cli

    baselines = baselines.result()
    # Timing: of the whole call that trained the group.
    call = pipeline.RunInfo(whole.seconds, whole.compile_seconds, int(whole.env_steps.sum()), len(whole.env_steps))
    trained_with = {"runs": sum(len(part.env_steps) for _, _, part in trained),
                    "distinct_runs": len(whole.env_steps), "jobs": len(group)}
    for job, (params, points, part), found in zip(group, trained, baselines, strict=True):
        results, _ = pipeline.results(job.setup, params, points, part, found)
        outdir = results_dir / job.experiment / mdp / stamp / job.subdir
        outdir.mkdir(parents=True, exist_ok=True)
        cli.write_outputs(job.setup, results, call, outdir, figures=bool(job.cfg.output.figures),
                          extra=dict(extra, config=OmegaConf.to_container(job.cfg, resolve=True),
                                     trained_with=trained_with))
        cli._record(outdir, job.setup, "complete")
        mape = ", ".join(f"{np.mean(r.metrics['mape']):.2f}" for r in results)
        log.info(f"[aquajax] {job.experiment} {job.subdir or ''}: MAPE % (mean over seeds) {mape}; {outdir}")


def main(argv: list[str] | None = None) -> None:
    devices.use_all_cores()
    devices.use_compilation_cache()
    matplotlib.use("Agg")  # files only, whatever the session's display (figures are drawn on a second thread)
    parser = argparse.ArgumentParser(prog="aquajax-study", description=__doc__.splitlines()[0])
    parser.add_argument("mdp", nargs="+", help="MDP presets (conf/mdp/): tracking, literal, authors_code, tuned")
    parser.add_argument("--experiments", default=",".join(PAPER_STUDY),
                        help=f"comma-separated experiment configs (default: {','.join(PAPER_STUDY)})")
    parser.add_argument("--results", default="results", help="results directory (default: results)")
    parser.add_argument("--no-progress", action="store_true", help="no progress lines")
    parser.add_argument("overrides", nargs="*", default=[], help="after --: key=value overrides for every job")
    args, rest = parser.parse_known_args(argv)
    overrides = [o for o in (args.overrides + rest) if o != "--"]
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    logging.getLogger("jax._src.xla_bridge").setLevel(logging.WARNING)
    experiments = [e for e in args.experiments.split(",") if e]
    available = sorted(p.stem for p in (config.conf_dir() / "experiment").glob("*.yaml"))
    try:
        for name in experiments:
            if name not in available:
                raise ValueError(f"--experiments: unknown experiment {name!r}; allowed: {available}")
        known = sorted(p.stem for p in (config.conf_dir() / "mdp").glob("*.yaml"))
        for mdp in args.mdp:
            if mdp not in known:
                raise ValueError(f"unknown MDP preset {mdp!r}; allowed: {known}")
        t0 = time.perf_counter()
        run_presets(args.mdp, experiments, overrides, Path(args.results), progress=not args.no_progress)
        log.info(f"[aquajax] study of {', '.join(args.mdp)} done in {time.perf_counter() - t0:.0f} s")
    except ValueError as err:
        print(f"aquajax-study: error: {err}", file=sys.stderr)
        sys.exit(2)


if __name__ == "__main__":
    main()
