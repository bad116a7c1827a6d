"""Whole seasons on simulated farms the model does not know: ``aquajax-farms RUN_DIR``.

    aquajax-farms outputs/2026-12-18/10-00-00 farms=256 disturbance=all every=7 n_weighed=50 cv=0.15

Each farm's true growth coefficients, stocking weight and water are drawn from a disturbance
scenario (:mod:`aquajax.sim.disturbance`, one draw per farm from ``seed``) that no strategy knows.
The farmer sees the fish only through a weighing every ``every`` days (and on stocking): the mean
of ``n_weighed`` fish whose weights scatter log-normally around the true mean with coefficient of
variation ``cv``, so the weighing errs by about ``cv / sqrt(n_weighed)``. Between weighings the
farmer's estimate is the strategy's model stepped from the last weighing through the rations
given, in the day's measured water (``measured_water=false``: in the model's own water). Every
day the strategy advises a feeding level on the estimate; the farm gives that ration in grams
(``ration_max * f * w_estimate``), which the true fish eat as their own feeding level (at most
the maximal ration). Strategies (``strategies=a,b``; default: the run's own and every yardstick):

- ``table``: the run's tables as they deploy (farm i uses seed i mod seeds);
- ``table_shield``: the same inside the safety band of :func:`aquajax.evaluation.shielding.controls`
  (``band``, default 5 %, checked at the next weighing, falling back to the fine DP);
- ``table_online``: the tables learning from each farm's weighings and rations
  (:mod:`aquajax.farm.online`, greedy, after every weighing), through ``seasons`` seasons on the same
  farm (its fish restocked, its table kept): a weighing judges the days before it, states (week,
  weight class) the farm has already left, so what a table learns shows in the next season;
- ``table_online_shield``: both, what ``aquajax-advise records=...`` does on a farm;
- ``table_dyna``, ``table_dyna_shield``: model-based table learning: after every weighing each
  logged day's state has every action backed up from the run's model, scaled by the growth the
  weighings showed (:func:`aquajax.farm.online.model_update`), so the actions the farm did not take
  are re-valued too; through ``seasons`` seasons as ``table_online``;
- ``table_replan``, ``table_replan_shield``: certainty-equivalent table learning: after each season
  the farm's coefficients are refitted to its records (as for ``mpc_recalibrated``) and its table's
  actions improved by table search on that model, starting from them, in the water the season
  logged (:func:`aquajax.farm.seasons.replanned`); the next season estimates, shields and acts on
  the refitted model; through ``seasons`` seasons on the same farm;
- ``network``, ``network_shield`` (a deep learner's run, ``learner=ppo``, instead of the tables'):
  each farm's seed's network acting deterministically on the estimate (and the model's water, if it
  observes water), alone and inside the band (its level kept if, held until the next weighing, it
  stays in the band, else the fine DP's: :func:`aquajax.evaluation.shielding.held_or_fallback`);
- ``mpc``: MPC re-planned daily from the estimate on the run's nominal model;
- ``mpc_recalibrated``: MPC on the model refitted to the farm's records
  (:func:`aquajax.farm.calibrate.calibrate`, of ``refit``: by default ``h`` and ``kmin`` for the Yang
  model, ``ED_food`` and ``RA`` for the bioenergetics model) every
  ``recalibrate`` days;
- ``feedback``, ``inverse``, ``dp_fine``: the weighing-driven chart, the one-step inverse and the
  fine DP of the run's baselines, on the estimate;
- ``inverse_recalibrated``: certainty-equivalent adaptive control: the one-step inverse on the model
  refitted as for ``mpc_recalibrated`` (on every farm, not only the first ``mpc_farms``);
- ``inverse_bias``: a residual learner: the one-step inverse and the estimate on the model's growth
  times a per-farm bias, moved at each weighing by (the growth seen / the growth expected) to the
  power ``bias_step`` (:func:`aquajax.farm.seasons.learnt_bias`).

Every strategy is judged on the last season (the same weighings' noise for all); the tables
deploy as the run does, or by ``unvisited=argmax|nearest`` (:mod:`aquajax.tabular.policy`). MPC runs on
the first ``mpc_farms`` farms (one farm after the other, as in :mod:`aquajax.commands.robustness`); a
farm's refit that the calibration refuses keeps its model (counted). Writes
``RUN_DIR/farms/<scenario>/farms.json`` (per strategy the distribution over farms of MAPE, final
weight, feed and FCR, the share within 5 % of the target final weight, how often the shield
restricted the table or fell back, the estimate's error, the median MAPE of each season of a
learning table, the refitted coefficients' error) and ``farms.png``, and prints a table. Only
daily decisions (``env.step_days=1``) are supported.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
from pathlib import Path

import numpy as np

from aquajax import config
from aquajax.config import schema, settings
from aquajax.farm import calibrate, seasons
from aquajax.reporting import rundir
from aquajax.sim import disturbance
from aquajax.sim.growth import PRESETS
from aquajax.tabular import policy


def table(rows: dict[str, dict], label: str) -> str:
    """One screen: per strategy the median and 5-95 % range of MAPE, median feed, the share within
    5 % of the target, how often the shield acted and the estimate's median error."""
    lines = [f"[aquajax] simulated farms under disturbance={label} (median, 5-95 % over farms):",
             f"  {'strategy':<22}{'farms':>6}{'MAPE %':>9}{'5-95 %':>17}{'feed g':>9}{'within 5 %':>11}"
             f"{'shield':>8}{'est. err %':>11}{'s':>7}"]
    for name, r in rows.items():
        m, acted = r["mape"], r.get("shield")
        shield = f"{100 * (acted['restricted'] + acted['fallback']):.0f}%" if acted else "-"
        lines.append(f"  {name:<22}{r['cages']:>6}{m['p50']:>9.2f}{m['p5']:>8.2f} - {m['p95']:<7.2f}"
                     f"{r['total_food']['p50']:>9.1f}{100 * r['share_within_5pct']:>10.0f}%{shield:>8}"
                     f"{r['estimate_error_pct']:>11.2f}{r['seconds']:>7.1f}")
    return "\n".join(lines)


def run(run_dir: Path, scenario_name: str, overrides: dict, options: seasons.Options) -> Path:
    """Simulate the farms on a finished run; write farms.json and farms.png; return the directory."""
    if scenario_name not in disturbance.NAMES:
        raise ValueError(f"disturbance={scenario_name!r} is unknown; allowed: {list(disturbance.NAMES)}")
    scenario = config.scenario(scenario_name, overrides)
    seasons.check(options)  # before loading the run
    setup, learnt = rundir.load_run(run_dir)
    found, plants = seasons.simulate(setup, learnt, scenario, options)
    target = float(np.asarray(setup.params.env.w_ref)[setup.static.env.horizon])
    nominal = setup.params.env.growth
    rows = {name: seasons.summarise(name, result, plants, target, nominal) for name, result in found.items()}
    label = scenario_name if options.truth is None else f"{scenario_name}+truth_{options.truth}"
    where = Path(run_dir) / "farms" / label
    where.mkdir(parents=True, exist_ok=True)
    payload = {"scenario": scenario._asdict(), "options": options._asdict(), "target_final_weight": target,
               "strategies": rows}
    (where / "farms.json").write_text(json.dumps(payload, indent=2) + "\n")
    import matplotlib

    matplotlib.use("Agg")
    from aquajax.reporting import plots

    outcomes = {k: v.outcome for k, v in found.items()}
    plots.save(plots.robustness_figure(outcomes, label, target, "simulated farms"), where / "farms.png")
    print(table(rows, label))
    print(f"[aquajax] wrote {where / 'farms.json'} and farms.png")
    return where


_D, _R = seasons.Options(), seasons.OPTION_RULES
SCENARIOS, STRATEGIES = disturbance.NAMES, seasons.STRATEGIES


@dataclasses.dataclass(frozen=True)
class Settings:
    """aquajax-farms' settings; the defaults and ranges are the simulation's (:class:`aquajax.farm.seasons.Options`)."""

    disturbance: str = settings.option("all", help="the scenario the farms are drawn from (conf/disturbance/)",
                                       choices=SCENARIOS)
    scenario: dict[str, float] = settings.option({}, help="a value of the scenario's", key="disturbance",
                                                 entries=schema.DisturbanceConfig)
    farms: int = settings.option(_D.farms, _R["farms"], "simulated farms")
    seed: int = settings.option(_D.seed, _R["seed"], "the farms' draws and the weighings' noise")
    every: int = settings.option(_D.every, _R["every"], "days between weighings")
    n_weighed: int = settings.option(_D.n_weighed, _R["n_weighed"], "fish weighed at each weighing")
    cv: float = settings.option(_D.cv, _R["cv"], "coefficient of variation of the fish weights in a cage")
    band: float = settings.option(_D.band, _R["band"], "the shield's band: relative distance to the reference at "
                                  "the next weighing", key="shield.band")
    recalibrate: int = settings.option(_D.recalibrate, _R["recalibrate"], "days between two calibrations of "
                                       "mpc_recalibrated and inverse_recalibrated")
    refit: tuple[str, ...] | None = settings.option(_D.refit, help="the coefficients the recalibrated and "
                                                    "replanned strategies refit (null: the model's default, Yang's "
                                                    "h,kmin, bioenergetics' ED_food,RA)", choices=calibrate.FITTABLE)
    mpc_farms: int = settings.option(_D.mpc_farms, _R["mpc_farms"], "farms the two MPC strategies run on (the first)")
    measured_water: bool = settings.option(_D.measured_water, help="the estimate between weighings steps the model "
                                           "in the day's measured water")
    alpha: float | None = settings.option(_D.alpha, _R["alpha"], "online learning's step (null: the run's "
                                          "agent.alpha)", key="online.alpha")
    seasons: int = settings.option(_D.seasons, _R["seasons"], "seasons the learning and replanned tables go "
                                   "through; the last is judged")
    bias_step: float = settings.option(_D.bias_step, _R["bias_step"], "inverse_bias: the power of each weighing's "
                                       "ratio of seen to expected growth the bias moves by")
    unvisited: str | None = settings.option(_D.unvisited, help="what a table deploys where nothing was learnt "
                                            "(null: the run's)", choices=policy.RULES)
    strategies: tuple[str, ...] | None = settings.option(_D.strategies, help="the strategies simulated (null: the "
                                                         "run's own, tables' or networks', and every yardstick)",
                                                         choices=STRATEGIES)
    truth: str | None = settings.option(_D.truth, help="the growth preset the fish grow by (null: the run's model); "
                                        "the strategies plan with the run's", choices=sorted(PRESETS))


def parse(argv: list[str] | None) -> tuple[Path, str, dict, seasons.Options]:
    parser = argparse.ArgumentParser(
        prog="aquajax-farms", formatter_class=argparse.RawDescriptionHelpFormatter,
        description="Whole seasons on simulated farms the policies do not know.",
        epilog=settings.help_text(Settings) + "\n\nexample: aquajax-farms outputs/latest farms=256 "
               "disturbance=all every=7 n_weighed=50")
    parser.add_argument("run_dir", type=Path, help="a finished aquajax-train run directory (or a point_NNN/)")
    parser.add_argument("settings", nargs="*", metavar="key=value", help="the settings below")
    args = parser.parse_args(argv)
    chosen = dataclasses.asdict(settings.parse(Settings, args.settings))
    name, fields = chosen.pop("disturbance"), chosen.pop("scenario")
    return args.run_dir, name, fields, seasons.Options(**chosen)


def main(argv: list[str] | None = None) -> None:
    try:
        run_dir, name, fields, options = parse(argv)
        run(run_dir, name, fields, options)
    except ValueError as err:
        print(f"aquajax-farms: error: {err}", file=sys.stderr)
        sys.exit(2)


if __name__ == "__main__":
    main()
