"""``aquajax-train``: the Hydra command line around the batched trainer.

    aquajax-train                                   # the paper's cage experiment, 10 seeds
    aquajax-train system=tank train.episodes=30000
    aquajax-train -m agent.alpha=0.1,0.5 reward=l2,l1

Outputs go to the Hydra run directory (see README, "Outputs").
"""

from __future__ import annotations

import json
import logging
import shutil
import sys
from pathlib import Path

import hydra
import matplotlib
import numpy as np
from omegaconf import DictConfig

from aquajax import config, io, pipeline, plots, report
from aquajax.baselines import suite


def write_outputs(setup: config.Setup, results, info: pipeline.RunInfo, outdir: Path, figures=True):
    """Write every output file of a run into ``outdir`` (one subdirectory per grid point)."""
    settings = config.describe(setup)
    settings["timing"] = {"train_seconds": info.seconds, "compile_seconds": info.compile_seconds,
                          "env_steps": info.env_steps,
                          "env_steps_per_s": info.env_steps / max(info.seconds, 1e-9)}
    index = []
    for i, result in enumerate(results):
        where = outdir if len(results) == 1 else outdir / f"point_{i:03d}"
        where.mkdir(parents=True, exist_ok=True)
        summary = io.write_metrics(where / "metrics.json", result, settings)
        io.write_tables(where / "q_tables.npz", result)
        seed = io.best_seed(result)
        io.write_schedule(where / "schedule.csv", result, setup.reference, seed)
        if result.baselines:
            io.write_baselines(where / "baselines.json", result)
            io.write_baseline_schedule(where / "baselines_schedule.csv", result, setup.reference)
        if figures:
            days = setup.reference.day
            plots.save(plots.growth_figure(result, days, seed), where / "growth.png")
            plots.save(plots.policy_figure(result), where / "policy_improvement.png")
        index.append({"dir": str(where.relative_to(outdir)) or ".", "point": result.point,
                      "mape_mean": summary["mape"]["mean"], "episodes_mean": summary["episodes"]["mean"],
                      "versus_paper": report.paper_comparison(
                          dict(settings, reward=result.point.get("reward.kind", setup.reward)), summary)})
    if len(results) > 1:
        (outdir / "grid.json").write_text(json.dumps(index, indent=2) + "\n")
    return index


def train_from_config(cfg: DictConfig, outdir: Path) -> list[dict]:
    setup = config.resolve(cfg)  # every check happens here, before compiling
    results, info = pipeline.run(setup, progress=bool(cfg.output.progress))
    index = write_outputs(setup, results, info, outdir, figures=bool(cfg.output.figures))
    for row in index:
        print(f"[aquajax] {row['dir']}: MAPE {row['mape_mean']:.2f} % (mean over {setup.seeds} seeds), "
              f"episodes {row['episodes_mean']:.0f}  {row['point'] or ''}")
    if len(index) == 1:
        print(f"[aquajax] {index[0]['versus_paper']}")
        if results[0].baselines:
            print(comparison_table(results[0]))
    print(f"[aquajax] trained {info.runs} runs, {info.env_steps:.3g} env steps in {info.seconds:.1f} s; "
          f"outputs in {outdir}")
    return index


def comparison_table(result: pipeline.PointResult) -> str:
    """Q-learning beside every baseline that ran: MAPE, final weight, food, FCR, objective, seconds."""
    lines = ["[aquajax] Q-learning beside the baselines (same reference, system and reward; objective = "
             "undiscounted training reward, higher is better):",
             f"  {'policy':<24}{'MAPE %':>16}{'final g':>10}{'food g':>9}{'FCR':>7}{'objective':>11}{'s':>6}"]
    m = result.metrics
    n = len(m["mape"])
    lines.append(f"  {f'Q-learning ({n} seeds)':<24}{np.mean(m['mape']):>8.2f} +- {np.std(m['mape']):<5.2f}"
                 f"{np.mean(m['final_weight']):>10.1f}{np.mean(m['total_food']):>9.1f}{np.mean(m['fcr']):>7.3f}"
                 f"{np.mean(result.objective):>11.3f}{'':>6}")
    for name, b in result.baselines.items():
        bm = b.metrics
        lines.append(f"  {suite.LABELS[name]:<24}{bm['mape']:>8.2f}{'':8}{bm['final_weight']:>10.1f}"
                     f"{bm['total_food']:>9.1f}{bm['fcr']:>7.3f}{b.objective:>11.3f}{b.seconds:>6.1f}")
    if result.dp_agreement is not None:
        lines.append(f"  greedy actions equal to DP's on the states Q-learning visits: "
                     f"{100 * np.mean(result.dp_agreement):.0f} % (mean over seeds)")
    return "\n".join(lines)


def _app(cfg: DictConfig) -> None:
    matplotlib.use("Agg")  # files only, whatever the session's display
    logging.getLogger("jax._src.xla_bridge").setLevel(logging.WARNING)  # no "no TPU" notice
    outdir = Path(hydra.core.hydra_config.HydraConfig.get().runtime.output_dir)
    try:
        train_from_config(cfg, outdir)
    except ValueError as err:
        print(f"aquajax-train: error: {err}", file=sys.stderr)
        _remove_bookkeeping_only(outdir)
        sys.exit(2)


def _remove_bookkeeping_only(outdir: Path) -> None:
    """Delete a run directory that holds nothing but Hydra's own files (no partial output)."""
    if outdir.is_dir() and all(p.name == ".hydra" or p.suffix == ".log" for p in outdir.iterdir()):
        shutil.rmtree(outdir, ignore_errors=True)


def main() -> None:
    hydra.main(version_base="1.3", config_path=str(config.conf_dir()), config_name="config")(_app)()


if __name__ == "__main__":
    main()
