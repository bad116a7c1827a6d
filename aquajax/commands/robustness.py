"""Every policy of a finished run on thousands of disturbed cages (or tanks): distributions, not one run.

    aquajax-robustness RUN_DIR disturbance=all cages=4096 seed=0 [forcing=WATER.csv] [shield=false]

The policies are those of the run: each seed's Q-table, deploying what the run
deploys (``evaluate.unvisited``, or ``unvisited=argmax|nearest`` here: the rule for
states training never visited, :mod:`aquajax.tabular.policy`) and acting on the weight
measured each day (a deep learner's run: each seed's deterministic network,
``policy_params.npz``, observing its own cage); each table also inside the shield, as
``aquajax-advise`` deploys it (``q_shield_seed<i>``: every day the allowed actions are those whose
level, held to the next weighing every ``shield.every`` steps, keeps the nominal model's fish
within ``shield.band`` of the reference there; none allowed: the fine DP's; a network's,
``<learner>_shield_seed<i>``: its own controls while they keep the fish in the band, else the fine
DP's; ``shield=false`` leaves these rows out), and the baselines recomputed on the run's nominal
model: the oracle's open-loop schedule, MPC re-planning every day from the
measured weight with the nominal model, the DP and searched tables, the
fine-grid DP's value function, the farm feeding table, the constant
ration, the feeding chart rescaled by weighings (its gains tuned on the
nominal model) and the one-step inverses (predicting with the nominal
model, as MPC plans with it). Each is rolled out on the same ``cages`` disturbed systems
(:mod:`aquajax.sim.disturbance`, one draw per cage from ``seed``), in one
``vmap``. MPC solves an optimisation every day for every cage, so it runs on
the first ``mpc_cages`` of them (default 32; its cost is printed).

Writes ``RUN_DIR/robustness/<scenario>/robustness.json`` (per policy: mean,
std and the 5/25/50/75/95 % percentiles of MAPE, final weight, total feed and
FCR, and the share of cages whose final weight is within 5 % of the target)
and ``robustness.png``, and prints a one-screen table. With ``forcing=WATER.csv`` (a measured
temperature and oxygen record, the CSV of ``system.forcing_path``) the cages live in that water,
alone unless a ``disturbance=`` is given (its draws then on top), and the results go to
``RUN_DIR/robustness/<scenario>+<record's name>/``.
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
from aquajax.evaluation import shielding
from aquajax.experiment.robustness import Shield, evaluate_policies, over_seeds, policies, poor_water_share, summarise
from aquajax.ranges import at_least, within
from aquajax.reporting.rundir import load_run, measured_water
from aquajax.sim import disturbance, growth
from aquajax.tabular import policy


def table(rows: dict[str, dict], scenario: str) -> str:
    """One screen: per policy the median and 5-95 % range of MAPE, median final weight and feed."""
    lines = [f"[aquajax] robustness under disturbance={scenario} (median, 5-95 % over cages):",
             f"  {'policy':<20}{'cages':>6}{'MAPE %':>9}{'5-95 %':>17}{'final g':>9}{'feed g':>9}"
             f"{'within 5 %':>11}{'s':>7}"]
    for name, r in rows.items():
        m = r["mape"]
        lines.append(f"  {name:<20}{r['cages']:>6}{m['p50']:>9.2f}{m['p5']:>8.2f} - {m['p95']:<7.2f}"
                     f"{r['final_weight']['p50']:>9.1f}{r['total_food']['p50']:>9.1f}"
                     f"{100 * r['share_within_5pct']:>10.0f}%{r['seconds']:>7.1f}")
    for shielded in (False, True):
        seeds = over_seeds(rows, shielded)
        if seeds is None:
            continue
        m, p95, share = seeds["mape_p50"], seeds["mape_p95"], seeds["share_within_5pct"]
        lines.append(f"  {'shielded, ' if shielded else ''}over the {seeds['seeds']} seeds (median, range): MAPE "
                     f"{m['median']:.2f} ({m['min']:.2f}-{m['max']:.2f}), 95th percentile {p95['median']:.1f}, "
                     f"within 5 % {100 * share['median']:.0f} % ({100 * share['min']:.0f}-{100 * share['max']:.0f} "
                     f"%), feed {seeds['feed_p50']['median']:.0f} g")
    return "\n".join(lines)


SCENARIOS = disturbance.NAMES


@dataclasses.dataclass(frozen=True)
class Settings:
    """aquajax-robustness's settings."""

    disturbance: str | None = settings.option(None, help="the scenario the cages are drawn from (conf/disturbance/; "
                                              "null: all, or none with forcing=: the record alone)",
                                              choices=SCENARIOS)
    scenario: dict[str, float] = settings.option({}, help="a value of the scenario's", key="disturbance",
                                                 entries=schema.DisturbanceConfig)
    cages: int = settings.option(4096, at_least(1), "disturbed cages (or tanks) every policy is rolled out on")
    seed: int = settings.option(0, at_least(0), "the cages' draw")
    mpc_cages: int = settings.option(32, at_least(0), "the cages MPC runs on (the first ones; 0: no MPC)")
    unvisited: str | None = settings.option(None, help="what a table deploys where training never went "
                                            "(null: the run's evaluate.unvisited)", choices=policy.RULES)
    forcing: str | None = settings.option(None, help="a measured water record (the CSV of system.forcing_path) "
                                          "the cages live in, the scenario on top")
    truth: str | None = settings.option(None, help="the growth preset the fish grow by (null: the run's model); "
                                        "the policies plan with the run's", choices=sorted(growth.PRESETS))
    shield: bool = settings.option(True, help="also roll out each table inside the shield, as aquajax-advise "
                                   "deploys it (q_shield_seed<i>; a deep learner's networks: <learner>_shield_seed<i>)")
    band: float = settings.option(shielding.BAND, within(0, 1, "()"), "the shield's band: relative distance to the "
                                  "reference allowed at the next weighing", key="shield.band")
    every: int = settings.option(shielding.EVERY, at_least(1, " steps"), "steps between the weighings the shield "
                                 "checks against", key="shield.every")

    @property
    def scenario_name(self) -> str:
        """The scenario: ``disturbance``, else all (none with a water record: the record alone)."""
        return self.disturbance or ("all" if self.forcing is None else "none")


def run(run_dir: Path, chosen: Settings) -> Path:
    """Evaluate a run's policies under ``chosen`` (checked by :func:`aquajax.config.settings.parse`);
    write robustness.json and .png; return the directory.

    With ``chosen.forcing`` (a measured water record) the cages live in that water instead of the
    run's, the scenario on top (``disturbance=none``: the record alone); the policies stay those of
    the run's nominal model. The results go to ``robustness/<scenario>``
    (``robustness/<scenario>+<record's name>`` with a record)."""
    unvisited, forcing_path = chosen.unvisited, chosen.forcing
    scenario_name = chosen.scenario_name
    cages, seed, mpc_cages = chosen.cages, chosen.seed, chosen.mpc_cages
    scenario = config.scenario(scenario_name, chosen.scenario)  # composed as aquajax-train disturbance=<name> would
    setup, learnt = load_run(run_dir)
    water = None if forcing_path is None else measured_water(run_dir, forcing_path)
    if unvisited is not None and setup.deep is not None:
        raise ValueError(f"unvisited={unvisited} is a table's rule; {run_dir} holds learner={setup.learner}'s networks")
    setup = setup if unvisited is None else setup._replace(unvisited=unvisited)
    config.check_warm_start(setup, "unvisited")  # a warm-started table deploys its argmax
    if mpc_cages == 0:
        setup = setup._replace(baselines=setup.baselines._replace(
            names=tuple(n for n in setup.baselines.names if n != "mpc")))
    truth = None if chosen.truth is None else growth.preset(chosen.truth)
    if truth is not None and type(truth) is not type(setup.params.env.growth):
        raise ValueError(f"truth={chosen.truth} grows the fish by the {growth.model_of(truth).NAME} model, not "
                         f"the run's {growth.model_of(setup.params.env.growth).NAME}: these rollouts feed the fish "
                         f"the planner's feeding level, which the two models read differently; aquajax-farms "
                         f"truth={chosen.truth} feeds rations in grams")
    shield = Shield(chosen.band, chosen.every) if chosen.shield else None
    outcomes, plants = evaluate_policies(setup, policies(setup, learnt, shield=shield), scenario, cages, seed,
                                         mpc_cages, water, truth)
    poor = poor_water_share(plants, setup.static.env.horizon)
    if poor > 0:
        print(f"[aquajax] warning: in {100 * poor:.3g} % of the {cages} cages the water leaves the model's fish under "
              f"{100 * growth.NEAR_ZERO_GROWTH:.0f} % of their anabolism at Topt (median over the culture days): "
              f"they can hardly grow, whatever they are fed")
    target = float(np.asarray(setup.params.env.w_ref)[setup.static.env.horizon])
    rows = {name: summarise(o, target) for name, o in outcomes.items()}
    label = scenario_name if forcing_path is None else f"{scenario_name}+{Path(forcing_path).stem}"
    label = label if chosen.truth is None else f"{label}+truth_{chosen.truth}"
    where = Path(run_dir) / "robustness" / label
    where.mkdir(parents=True, exist_ok=True)
    payload = {"scenario": scenario._asdict(), "forcing": forcing_path, "truth": chosen.truth, "cages": cages,
               "seed": seed,
               "target_final_weight": target, "unvisited": setup.unvisited, "policies": rows,
               "shield": None if shield is None else shield._asdict(), "over_seeds": over_seeds(rows),
               "over_seeds_shielded": over_seeds(rows, shielded=True)}
    (where / "robustness.json").write_text(json.dumps(payload, indent=2) + "\n")
    import matplotlib

    matplotlib.use("Agg")
    from aquajax.reporting import plots

    plots.save(plots.robustness_figure(outcomes, scenario_name, target), where / "robustness.png")
    print(table(rows, label))
    print(f"[aquajax] wrote {where / 'robustness.json'} and robustness.png")
    return where


def parse(argv: list[str] | None) -> tuple[Path, Settings]:
    parser = argparse.ArgumentParser(
        prog="aquajax-robustness", formatter_class=argparse.RawDescriptionHelpFormatter,
        description="Every policy of a finished run on many disturbed cages or tanks.",
        epilog=settings.help_text(Settings) + "\n\nexample: aquajax-robustness outputs/latest disturbance=all "
               "cages=4096 seed=0")
    parser.add_argument("run_dir", type=Path, help="a finished aquajax-train run directory (or a point_NNN/ of a grid)")
    parser.add_argument("settings", nargs="*", metavar="key=value", help="the settings below")
    args = parser.parse_args(argv)
    return args.run_dir, settings.parse(Settings, args.settings)


def main(argv: list[str] | None = None) -> None:
    try:
        run_dir, chosen = parse(argv)
        run(run_dir, chosen)
    except ValueError as err:
        print(f"aquajax-robustness: error: {err}", file=sys.stderr)
        sys.exit(2)


if __name__ == "__main__":
    main()
