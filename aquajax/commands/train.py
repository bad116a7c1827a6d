"""``aquajax-train``: the Hydra command line around the batched trainer.

    aquajax-train                                   # the default cage experiment, 10 seeds
    aquajax-train system=tank train.episodes=30000
    aquajax-train -m agent.alpha=0.1,0.5 reward=l2,l1

Outputs go to the Hydra run directory (see docs/outputs.md). A run directory
holds the results of one configuration only: ``run.json`` records its
fingerprint, a directory holding another configuration's results is refused
(``overwrite=true`` clears it first), and ``resume=true`` continues a killed
run from its checkpoint. SIGINT and SIGTERM stop training after the current
chunk, write the checkpoint and exit with one line saying how to resume.
Everything the run says goes through ``logging`` (the console and the run
directory's ``cli.log``).
"""

from __future__ import annotations

import json
import logging
import os
import shutil
import signal
import sys
from pathlib import Path

import hydra
import numpy as np
from hydra.core.hydra_config import HydraConfig
from hydra.types import RunMode
from omegaconf import DictConfig, OmegaConf

from aquajax import config, learners
from aquajax.baselines import suite
from aquajax.experiment import pipeline
from aquajax.reporting import provenance, rundir
from aquajax.training import checkpoint, devices, runner

log = logging.getLogger("aquajax")


class _StopRequest:
    """SIGINT/SIGTERM handler: during training, ask to stop after the current chunk; otherwise
    (or on a second signal) stop at once."""

    def __init__(self):
        self.signum = None
        self.training = True

    def __call__(self, signum, frame):
        first = self.signum is None
        self.signum = signum
        if not (first and self.training):
            raise runner.Interrupted(-1, -1, None)

    def requested(self) -> bool:
        if self.signum is not None:
            self.training = False
        return self.signum is not None

    def training_done(self) -> None:
        """From now on a signal stops at once; one that came during the last chunk does so now."""
        self.training = False
        if self.signum is not None:
            raise runner.Interrupted(-1, -1, None)


def train_from_config(cfg: DictConfig, outdir: Path, stop: _StopRequest | None = None,
                      show_next: bool = False) -> list[dict]:
    """Resolve, train (resuming from ``outdir``'s checkpoint if any), evaluate and write a run;
    ``show_next``: end with the commands to run next on it."""
    setup = config.resolve(cfg)  # every check happens here, before compiling
    if _prepare(outdir, setup, bool(cfg.get("resume", False)), bool(cfg.get("overwrite", False))) == "complete":
        log.info(f"[aquajax] {outdir} already holds the complete results of this configuration; nothing to do")
        return []
    hooks = dict(progress=bool(cfg.output.progress), checkpoint=outdir / checkpoint.FILENAME,
                 should_stop=stop.requested if stop else None, after_training=stop.training_done if stop else None)
    if setup.deep is not None:  # rejax's agent, every seed in one jitted vmap
        from aquajax.experiment import deeprun

        results, info, policies = deeprun.run(setup, **hooks)
    else:  # trained in pinned processes, one per core (runner.process_count), which die with this one
        results, info = pipeline.run(setup, **hooks,
                                     processes=runner.process_count(len(config.grid_points(setup)) * setup.seeds))
    extra = {"provenance": provenance.collect(), "config": OmegaConf.to_container(cfg, resolve=True)}
    index = rundir.write_outputs(setup, results, info, outdir, figures=bool(cfg.output.figures), extra=extra)
    if setup.deep is not None:
        deeprun.save(outdir / deeprun.POLICY_FILE, policies)
    for line in summary_lines(index, setup.seeds):
        log.info(line)
    if len(index) == 1:
        if results[0].baselines:
            log.info(comparison_table(results[0], setup.learner))
    rundir.record(outdir, setup, "complete")
    (outdir / checkpoint.FILENAME).unlink(missing_ok=True)
    log.info(f"[aquajax] trained {info.runs} runs, {info.env_steps:.3g} env steps in {info.seconds:.1f} s; "
             f"outputs in {outdir}")
    if show_next:
        log.info("[aquajax] next:\n  " + "\n  ".join(next_commands(outdir, setup, len(index))))
    return index


def summary_lines(index: list[dict], seeds: int) -> list[str]:
    """The console summary of a run's points (``rundir.write_outputs``'s index): each point's MAPE over
    the seeds (mean +- std, median and interquartile range, worst seed), labelled by its
    subdirectory when there are several, and, for a run of the matching paper experiment only,
    the paper's row beside it."""
    lines = []
    for row in index:
        where = "" if row["dir"] == "." else f"{row['dir']}: "
        low, high = row["mape_iqr"]
        lines.append(f"[aquajax] {where}MAPE {row['mape_mean']:.2f} +- {row['mape_std']:.2f} % (mean +- std over "
                     f"{seeds} seeds), median {row['mape_median']:.2f} % (IQR {low:.2f}-{high:.2f}), worst "
                     f"{row['mape_worst']:.2f} %, episodes {row['episodes_mean']:.0f}"
                     f"{'  ' + str(row['point']) if row['point'] else ''}")
    if len(index) == 1 and index[0].get("versus_paper"):
        lines.append(f"[aquajax] {index[0]['versus_paper']}")
    return lines


def _results_in(outdir: Path) -> list[Path]:
    """What ``outdir`` holds besides Hydra's own bookkeeping (.hydra/, logs)."""
    if not outdir.is_dir():
        return []
    return [p for p in outdir.iterdir() if p.name != ".hydra" and p.suffix != ".log"]


def _prepare(outdir: Path, setup: config.Setup, resume: bool, overwrite: bool) -> str:
    """Make ``outdir`` ready for this configuration: "fresh", "resume" or "complete".

    Results of another configuration are refused unless ``overwrite`` (which clears them);
    ``resume`` continues from this configuration's checkpoint or skips a complete run.
    """
    if resume and overwrite:
        raise ValueError("resume=true and overwrite=true exclude each other")
    found = _results_in(outdir)
    record_path = outdir / rundir.RUN_RECORD
    record = json.loads(record_path.read_text()) if record_path.is_file() else None
    same = record is not None and record.get("fingerprint") == config.fingerprint(setup)
    if found and not same and not overwrite:
        what = "of another configuration" if record else "of unknown origin (no run.json)"
        raise ValueError(f"output directory {outdir} holds results {what}; pass overwrite=true to clear it, "
                         f"or choose another hydra.run.dir / hydra.sweep.dir")
    if resume and same:
        return "complete" if record.get("status") == "complete" else "resume"
    for path in found:  # overwrite, or a rerun of the same configuration without resume: start afresh
        shutil.rmtree(path) if path.is_dir() else path.unlink()
    outdir.mkdir(parents=True, exist_ok=True)
    rundir.record(outdir, setup, "running")
    return "fresh"


def _resume_hint(outdir: Path) -> str:
    hc = HydraConfig.get()
    overrides = [o for o in hc.overrides.task if not o.startswith(("resume=", "overwrite="))]
    if hc.mode == RunMode.MULTIRUN:
        where = f"hydra.sweep.dir={hc.sweep.dir}"
        return f"aquajax-train -m {' '.join(overrides)} resume=true {where}"
    return f"aquajax-train {' '.join(overrides)} resume=true hydra.run.dir={outdir}"


def _link_latest(outdir: Path, experiment: str | None, mdp: str | None) -> Path | None:
    """Point ``latest`` at this invocation's directory, beside it: ``results/<experiment>/<mdp>/latest``
    (an experiment's layout) or ``outputs/latest`` (``multirun/latest``: Hydra's default
    ``<date>/<time>`` layout). Returns the link, or None where the directory has neither layout."""
    hc = HydraConfig.get()
    target = Path(hc.sweep.dir if hc.mode == RunMode.MULTIRUN else outdir).resolve()
    if experiment and (target.parent.name, target.parent.parent.name) == (str(mdp), experiment):
        link, points_to = target.parent / "latest", target.name
    elif target.parent.parent.name in ("outputs", "multirun"):
        link, points_to = target.parent.parent / "latest", f"{target.parent.name}/{target.name}"
    else:
        return None
    tmp = link.parent / f".latest.{os.getpid()}"
    try:
        tmp.unlink(missing_ok=True)
        tmp.symlink_to(points_to)
        os.replace(tmp, link)
    except OSError as err:  # e.g. a file system without symlinks
        log.warning(f"[aquajax] could not point {link} at {points_to}: {err}")
        return None
    return link


def next_commands(outdir: Path, setup: config.Setup, points: int) -> list[str]:
    """The commands a user runs next on this run directory, ready to paste, each with what it gives."""
    where = _shown(outdir)
    run = where if points == 1 else f"{where}/point_000"
    third = len(setup.reference.day) // 3  # a day a third into the culture, and its reference weight
    commands = [(f"aquajax-report {where}", "the run's table (a paper table: the paper's values beside)"),
                (f"aquajax-robustness {run} cages=1024", "every policy on 1024 disturbed cages")]
    if setup.deep is None:
        day, weight = int(setup.reference.day[third]), float(setup.reference.weight[third])
        advise = f"aquajax-advise {run} day={day} weight={weight:.0f}"
        commands.insert(0, (advise, "today's ration from today's weighing"))
    width = max(len(c) for c, _ in commands)
    return [f"{c:<{width}}  # {what}" for c, what in commands]


def _shown(path: Path) -> str:
    """``path`` relative to the working directory where it lies below it (shorter to paste)."""
    try:
        return str(Path(path).resolve().relative_to(Path.cwd().resolve()))
    except ValueError:
        return str(path)


GAP_TO = ("oracle", "table_search", "dp")  # the yardsticks a learner's gap is given to, best first


def comparison_table(result: pipeline.PointResult, learner: str = "q_learning") -> str:
    """The learner beside every baseline that ran (MAPE, final weight, food, FCR, objective,
    seconds), then its gap to the oracle, the best table (table search) and the table DP."""
    m = result.metrics
    n = len(m["mape"])
    learner = learners.label(learner)
    lines = [f"[aquajax] {learner} beside the baselines (same reference, system and reward; objective = "
             "undiscounted training reward, higher is better):",
             f"  {'policy':<24}{'MAPE %':>16}{'median':>8}{'final g':>10}{'food g':>9}{'FCR':>7}{'objective':>11}"
             f"{'s':>6}",
             f"  {f'{learner} ({n} seeds)':<24}{np.mean(m['mape']):>8.2f} +- {np.std(m['mape']):<5.2f}"
             f"{np.median(m['mape']):>8.2f}{np.mean(m['final_weight']):>10.1f}{np.mean(m['total_food']):>9.1f}"
             f"{np.mean(m['fcr']):>7.3f}{np.mean(result.objective):>11.3f}{'':>6}"]
    for name, b in result.baselines.items():
        bm = b.metrics
        lines.append(f"  {suite.LABELS[name]:<24}{bm['mape']:>8.2f}{'':16}{bm['final_weight']:>10.1f}"
                     f"{bm['total_food']:>9.1f}{bm['fcr']:>7.3f}{b.objective:>11.3f}{b.seconds:>6.1f}")
    gaps = [f"to {suite.LABELS[name]} {np.mean(m['mape']) - result.baselines[name].metrics['mape']:+.2f} "
            f"({np.mean(m['mape']) / result.baselines[name].metrics['mape']:.2f}x)"
            for name in GAP_TO if name in result.baselines]
    if gaps:
        lines.append(f"  gap of the mean MAPE (percentage points, and ratio): {'; '.join(gaps)}")
    if result.dp_agreement is not None:
        lines.append(f"  greedy actions equal to DP's on the states {learner} visits: "
                     f"{100 * np.mean(result.dp_agreement):.0f} % (mean over seeds)")
    return "\n".join(lines)


def _app(cfg: DictConfig) -> None:
    logging.getLogger("jax._src.xla_bridge").setLevel(logging.WARNING)  # no "no TPU" notice
    outdir = Path(HydraConfig.get().runtime.output_dir)
    stop = _StopRequest()
    previous = {s: signal.signal(s, stop) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        train_from_config(cfg, outdir, stop, show_next=HydraConfig.get().mode != RunMode.MULTIRUN)
        _link_latest(outdir, cfg.get("experiment"), cfg.get("mdp_name"))
    except ValueError as err:
        print(f"aquajax-train: error: {err}", file=sys.stderr)
        _remove_bookkeeping_only(outdir)
        sys.exit(2)
    except runner.Interrupted as err:
        name = signal.Signals(stop.signum).name if stop.signum else "signal"
        done = f"after {err.episodes}/{err.total} {err.unit}, " if err.episodes >= 0 else ""
        print(f"aquajax-train: stopped by {name} {done}checkpoint in {outdir}; resume with: {_resume_hint(outdir)}",
              file=sys.stderr)
        sys.exit(128 + (stop.signum or signal.SIGINT))
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)


def _remove_bookkeeping_only(outdir: Path) -> None:
    """Delete a run directory that holds nothing but Hydra's own files (no partial output)."""
    if outdir.is_dir() and all(p.name == ".hydra" or p.suffix == ".log" for p in outdir.iterdir()):
        shutil.rmtree(outdir, ignore_errors=True)


def main() -> None:
    devices.use_compilation_cache()
    try:  # each override (each value of a sweep) checked before Hydra composes: one line naming the key
        config.check_command_line(sys.argv[1:])
    except ValueError as err:
        print(f"aquajax-train: error: {err}", file=sys.stderr)
        sys.exit(2)
    hydra.main(version_base="1.3", config_path=str(config.conf_dir()), config_name="config")(_app)()


if __name__ == "__main__":
    main()
