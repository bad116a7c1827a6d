"""A finished run directory read back: its resolved configuration, what it learnt (the seeds'
Q-tables, ``q_tables.npz``, or a deep learner's networks, ``policy_params.npz``) and its setup.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from aquajax import config
from aquajax.experiment import pipeline
from aquajax.reporting import io, report
from aquajax.sim import forcing

LEARNT_FILES = ("q_tables.npz", "policy_params.npz")  # what a run learnt: tables, or a deep learner's policies


def run_config(run_dir: Path) -> dict:
    """The resolved configuration of a finished run directory (or one grid point's), its grid removed."""
    from omegaconf import OmegaConf

    learnt = [run_dir / name for name in LEARNT_FILES if (run_dir / name).is_file()]
    hydra_dir = next((d / ".hydra" for d in (run_dir, run_dir.parent) if (d / ".hydra" / "config.yaml").is_file()),
                     None)
    if not learnt or hydra_dir is None:
        raise ValueError(f"{run_dir} is not a finished aquajax run directory (needs q_tables.npz or "
                         f"policy_params.npz, and .hydra/)")
    cfg = OmegaConf.to_container(OmegaConf.load(hydra_dir / "config.yaml"), resolve=True)
    cfg["grid"] = {}
    return cfg


def measured_water(run_dir: Path, path: str) -> forcing.Forcing:
    """The water of the record at ``path`` over the run's culture period, read and checked as
    ``system.forcing_path`` is (a tank's temperature stays its action)."""
    cfg = run_config(Path(run_dir))
    cfg["system"]["forcing_path"] = str(Path(path).resolve())
    return config.resolve(cfg).params.env.forcing


def load_run(run_dir: Path):
    """The setup and what it learnt, of a finished run directory (or one grid point's directory):
    the trained tables (seeds, S, A), or a deep learner's :class:`aquajax.experiment.deeprun.Policies`."""
    run_dir = Path(run_dir)
    cfg = run_config(run_dir)
    point = json.loads((run_dir / "metrics.json").read_text()).get("point") or {}
    setup = config.resolve(cfg)
    setup = setup._replace(params=config.apply_point(setup.params, point))
    if setup.deep is not None:
        from aquajax.experiment import deeprun

        return setup, deeprun.load(run_dir / deeprun.POLICY_FILE, setup)
    with np.load(run_dir / "q_tables.npz") as data:
        return setup, data["q"]


RUN_RECORD = "run.json"  # fingerprint and status of the run directory's results


def write_outputs(setup: config.Setup, results, info: pipeline.RunInfo, outdir: Path, figures=True,
                  extra: dict | None = None):
    """Write every output file of a run into ``outdir`` (one subdirectory per grid point);
    ``extra`` (e.g. provenance and the resolved configuration) joins the recorded settings."""
    timing = {"train_seconds": info.seconds, "compile_seconds": info.compile_seconds,
              "env_steps": info.env_steps, "env_steps_per_s": info.env_steps / max(info.seconds, 1e-9)}
    index = []
    for i, result in enumerate(results):
        point_setup = setup._replace(params=config.apply_point(setup.params, result.point),
                                     reward=result.point.get("reward.kind", setup.reward))
        settings = dict(config.describe(point_setup), **(extra or {}), timing=timing)  # this point's values
        where = outdir if len(results) == 1 else outdir / f"point_{i:03d}"
        where.mkdir(parents=True, exist_ok=True)
        summary = io.write_metrics(where / "metrics.json", result, settings)
        seed = io.best_seed(result)
        io.write_schedule(where / "schedule.csv", result, setup.reference, seed, setup.stocking)
        if result.q is not None:  # a table (a deep learner's policies: deeprun.POLICY_FILE)
            io.write_tables(where / "q_tables.npz", result, setup)
            io.write_policy_table(where / "policy.csv", result, point_setup, seed)
        if result.baselines:
            io.write_baselines(where / "baselines.json", result)
            io.write_baseline_schedule(where / "baselines_schedule.csv", result, setup.reference)
        if figures:
            plots = _plots()
            days = setup.reference.day
            plots.save(plots.growth_figure(result, days, seed), where / "growth.png")
            if result.policy_changes is not None:
                plots.save(plots.policy_figure(result), where / "policy_improvement.png")
        index.append({"dir": str(where.relative_to(outdir)) or ".", "point": result.point,
                      **{f"mape_{k}": summary["mape"][k] for k in ("mean", "std", "median", "iqr", "worst")},
                      "episodes_mean": summary["episodes"]["mean"],
                      "versus_paper": report.paper_comparison(
                          dict(settings, reward=result.point.get("reward.kind", setup.reward)), summary)})
    if len(results) > 1:
        (outdir / "grid.json").write_text(json.dumps(index, indent=2) + "\n")
    return index


def record(outdir: Path, setup: config.Setup, status: str) -> None:
    record = {"fingerprint": config.fingerprint(setup), "status": status, "experiment": setup.experiment,
              "mdp": setup.mdp}
    (outdir / RUN_RECORD).write_text(json.dumps(record, indent=2) + "\n")


def _plots():
    """:mod:`aquajax.reporting.plots`, imported when a run draws its figures: matplotlib takes about 0.8 s to
    import, and every pinned training process imports this module."""
    import matplotlib

    matplotlib.use("Agg")  # files only, whatever the session's display
    from aquajax.reporting import plots

    return plots
