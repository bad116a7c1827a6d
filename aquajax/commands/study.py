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
pinned process per core, :mod:`aquajax.training.runner`); the baselines (in pinned processes of
their own) and each group's outputs are computed from a second thread beside it, and several
presets (``aquajax-study tracking literal``) train back to back.

Outputs are those of ``aquajax-train``, in the same places:
``<results>/<experiment>/<preset>/<date>_<time>[/<job>]/`` with ``latest`` pointing at the
newest, so ``aquajax-report`` and ``scripts/repro_summary.py`` read them as they are.
"""

from __future__ import annotations

import argparse
import logging
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import matplotlib
import numpy as np
from omegaconf import OmegaConf

from aquajax import config
from aquajax.experiment import pipeline, study
from aquajax.reporting import provenance, rundir
from aquajax.training import devices, runner

log = logging.getLogger("aquajax")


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
                groups.setdefault(study.training_key(job.setup), []).append(job)
            extra = {"provenance": provenance.collect()}
            baselines = {key: background.submit(study.shared_baselines, group) for key, group in groups.items()}
            for key, group in groups.items():
                _raise_failed(pending)
                trained, whole = study.train_together(group, progress)
                pending.append(background.submit(_write_group, group, trained, whole, baselines[key],
                                                 results_dir, mdp, stamp, extra))
            pending.append(background.submit(_link_latest, experiments, results_dir, mdp, stamp, t0))
        for future in pending:
            future.result()


def _jobs(mdp: str, experiments: list[str], overrides: list[str]) -> list[study.Job]:
    jobs = []
    for experiment in experiments:
        for job_overrides, subdir in study.expand(experiment, mdp, overrides):
            cfg = config.compose(job_overrides)
            setup = config.resolve(cfg)
            if setup.deep is not None:
                raise ValueError(f"learner={setup.learner}: aquajax-study trains tables together; a deep "
                                 f"learner sweeps with aquajax-train -m learner={setup.learner} KEY=A,B "
                                 "(docs/configuration.md)")
            jobs.append(study.Job(experiment, tuple(job_overrides), subdir, cfg, setup))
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


def _write_group(group: list[study.Job], trained: list, whole: runner.FitResult, baselines, results_dir: Path,
                 mdp: str, stamp: str, extra: dict) -> None:
    """Evaluate and write the outputs of a group's jobs (trained together in ``whole``; ``baselines``:
    the future of their :func:`study.shared_baselines`), each in
    ``<results_dir>/<experiment>/<mdp>/<stamp>/<job's sweep subdirectory>``."""
    baselines = baselines.result()
    # Timing: of the whole call that trained the group.
    call = pipeline.RunInfo(whole.seconds, whole.compile_seconds, int(whole.env_steps.sum()), len(whole.env_steps))
    trained_with = {"runs": sum(len(part.env_steps) for _, _, part in trained),
                    "distinct_runs": len(whole.env_steps), "jobs": len(group)}
    for job, (params, points, part), found in zip(group, trained, baselines, strict=True):
        results, _ = pipeline.results(job.setup, params, points, part, found)
        outdir = results_dir / job.experiment / mdp / stamp / job.subdir
        outdir.mkdir(parents=True, exist_ok=True)
        rundir.write_outputs(job.setup, results, call, outdir, figures=bool(job.cfg.output.figures),
                          extra=dict(extra, config=OmegaConf.to_container(job.cfg, resolve=True),
                                     trained_with=trained_with))
        rundir.record(outdir, job.setup, "complete")
        mape = ", ".join(f"{np.mean(r.metrics['mape']):.2f}" for r in results)
        log.info(f"[aquajax] {job.experiment} {job.subdir or ''}: MAPE % (mean over seeds) {mape}; {outdir}")


def parse(argv: list[str] | None) -> tuple[argparse.Namespace, list[str]]:
    """(the presets, experiments, results and progress; the overrides for every job), checked."""
    parser = argparse.ArgumentParser(prog="aquajax-study", description=__doc__.splitlines()[0],
                                     epilog="overrides for every job: key=value after the presets, or after --")
    parser.add_argument("mdp", nargs="+", metavar="preset", help="MDP presets (conf/mdp/): tracking, literal, "
                        "authors_code, tuned")
    parser.add_argument("--experiments", default=",".join(study.PAPER_STUDY),
                        help=f"comma-separated experiment configs (default: {','.join(study.PAPER_STUDY)})")
    parser.add_argument("--results", default="results", help="results directory (default: results)")
    parser.add_argument("--no-progress", action="store_true", help="no progress lines")
    argv = list(sys.argv[1:] if argv is None else argv)
    after = argv.index("--") if "--" in argv else len(argv)
    args = parser.parse_args(argv[:after])
    overrides = [a for a in args.mdp if "=" in a] + argv[after + 1:]
    args.mdp = [a for a in args.mdp if "=" not in a]
    args.experiments = [e for e in args.experiments.split(",") if e]
    groups = config.groups()
    for name in args.experiments:
        if name not in groups["experiment"]:
            raise ValueError(f"--experiments: unknown experiment {name!r}; allowed: {groups['experiment']}")
    for mdp in args.mdp:
        if mdp not in groups["mdp"]:
            raise ValueError(f"unknown MDP preset {mdp!r}; allowed: {groups['mdp']}")
    config.check_overrides(overrides)
    return args, overrides


def main(argv: list[str] | None = None) -> None:
    devices.use_compilation_cache()
    matplotlib.use("Agg")  # files only, whatever the session's display (figures are drawn on a second thread)
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    logging.getLogger("jax._src.xla_bridge").setLevel(logging.WARNING)
    try:
        args, overrides = parse(argv)
        t0 = time.perf_counter()
        run_presets(args.mdp, args.experiments, overrides, Path(args.results), progress=not args.no_progress)
        log.info(f"[aquajax] study of {', '.join(args.mdp)} done in {time.perf_counter() - t0:.0f} s")
    except ValueError as err:
        print(f"aquajax-study: error: {err}", file=sys.stderr)
        sys.exit(2)


if __name__ == "__main__":
    main()
