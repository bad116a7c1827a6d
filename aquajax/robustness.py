"""Every policy of a finished run on thousands of disturbed cages (or tanks): distributions, not one run.

    aquajax-robustness RUN_DIR disturbance=all cages=4096 seed=0 [forcing=WATER.csv]

The policies are those of the run: each seed's Q-table, deploying what the run
deploys (``evaluate.unvisited``, or ``unvisited=argmax|nearest`` here: the rule for
states training never visited, :mod:`aquajax.policy`) and acting on the weight
measured each day (a deep learner's run: each seed's deterministic network,
``policy_params.npz``, observing its own cage), and the baselines recomputed on the run's nominal
model: the oracle's open-loop schedule, MPC re-planning every day from the
measured weight with the nominal model, the DP and searched tables, the
fine-grid DP's value function, the farm feeding table, the constant
ration, the feeding chart rescaled by weighings (its gains tuned on the
nominal model) and the one-step inverses (predicting with the nominal
model, as MPC plans with it). Each is rolled out on the same ``cages`` disturbed systems
(:mod:`aquajax.disturbance`, one draw per cage from ``seed``), in one
``vmap``. MPC solves an optimisation every day for every cage, so it runs on
the first ``mpc_cages`` of them (default 32; its cost is printed).

Writes ``RUN_DIR/robustness/<scenario>/robustness.json`` (per policy: mean,
std and the 5/25/50/75/95 % percentiles of MAPE, final weight, total feed and
FCR, and the share of cages whose final weight is within 5 % of the target)
and ``robustness.png``, and prints a one-screen table. With ``forcing=WATER.csv`` (a measured
temperature and oxygen record, the CSV of ``system.forcing_path``) the cages live in that water,
the scenario's disturbances on top (``disturbance=none``: the record alone), and the results go to
``RUN_DIR/robustness/<scenario>+<record's name>/``.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from functools import partial
from pathlib import Path
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from aquajax import config, disturbance, env, evaluate, forcing, learners, metrics, policy, qlearning, settings
from aquajax.baselines import control, dp, farm, feedback, inverse, suite

PERCENTILES = (5, 25, 50, 75, 95)
REPORTED = ("mape", "final_weight", "total_food", "fcr")
WITHIN = 0.05  # a cage "reaches the target" when its final weight is within 5 % of the reference's
LEARNT_FILES = ("q_tables.npz", "policy_params.npz")  # what a run learnt: tables, or a deep learner's policies


class Outcome(NamedTuple):
    metrics: dict  # name -> (N,) values over the disturbed cages (METRICS, FCR NaN where undefined)
    seconds: float  # wall time of the policy's rollouts, compilation included
    cages: int


def _score(rollout: evaluate.Rollout) -> dict:
    return metrics.summary(rollout.w, rollout.w_ref, rollout.ration)


def _timed_over(fn, plants: env.EnvParams) -> Outcome:
    t0 = time.perf_counter()
    out = jax.block_until_ready(fn(plants))
    n = int(np.shape(plants.w0)[0])
    return Outcome({k: np.asarray(v) for k, v in out.items()}, time.perf_counter() - t0, n)


def _table_policy(q: np.ndarray, cfg: env.EnvConfig, grid):
    """A model-based table's greedy policy (every entry solved) acting on the weight measured each day."""
    table = jnp.asarray(q)
    return lambda plant: _score(evaluate.greedy_rollout(table, plant, cfg, grid))


def initial_table(setup: config.Setup) -> jax.Array:
    """The (S, A) table a run's training started from without a warm start."""
    cfg, grid, agent = setup.static.env, setup.static.grid, setup.params.agent
    return qlearning.initial_table(grid.n_states, cfg.n_actions, env.max_feed_actions(cfg), agent.q_init,
                                   agent.q_init_max_feed)


def deployed_actions(q: np.ndarray, setup: config.Setup) -> jax.Array:
    """A trained table's action in every state (S,): :func:`aquajax.policy.deployed` under
    ``setup.unvisited``."""
    return policy.deployed(jnp.asarray(q), initial_table(setup), setup.static.grid, setup.unvisited)


def _learnt_policy(q: np.ndarray, setup: config.Setup):
    """A trained table's deployed policy acting on the weight measured each day."""
    actions = deployed_actions(q, setup)
    return lambda plant: _score(evaluate.policy_rollout(actions, plant, setup.static.env, setup.static.grid))


def policies(setup: config.Setup, learnt, options: suite.Options | None = None) -> dict:
    """Name -> jitted function(plants, leaves (N, ...)) -> metrics dict (N,), for every policy of a run.

    ``learnt``: (seeds, S, A) trained tables, or a deep learner's :class:`aquajax.deeprun.Policies`
    (each seed's deterministic policy, observing the cage it is in). The baselines of
    ``options.names`` are recomputed on the setup's nominal model first (once; reuse the result
    across scenarios).
    """
    # MPC's L-BFGS solves go one system after the other: batched, their nested while loops run every
    # system until the slowest is done, several times slower (aquajax.baselines.suite).
    return {name: jax.jit(partial(jax.lax.map, fn) if name == "mpc" else jax.vmap(fn))
            for name, fn in _policies(setup, learnt, options).items()}


def _deep_policies(setup: config.Setup, found) -> dict:
    """``<learner>_seed<i>`` -> each seed's deterministic deep policy on a plant."""
    from aquajax import deeprl

    def one(i):
        params = jax.tree_util.tree_map(lambda x: x[i], found.params)
        return lambda plant: _score(deeprl.rollout(found.algo, params, found.fish, plant))

    return {f"{setup.learner}_seed{i}": one(i) for i in range(setup.seeds)}


def _policies(setup: config.Setup, learnt, options: suite.Options | None) -> dict:
    options = setup.baselines if options is None else options
    nominal, cfg, grid = setup.params.env, setup.static.env, setup.static.grid
    if setup.deep is not None:
        out = _deep_policies(setup, learnt)
    else:
        out = {f"q_seed{i}": _learnt_policy(q, setup) for i, q in enumerate(np.asarray(learnt))}
    found = suite.run(options._replace(names=tuple(n for n in options.names if n != "mpc")),
                      jax.tree_util.tree_map(lambda x: jnp.asarray(x)[None], nominal),
                      jnp.asarray(setup.params.agent.gamma)[None], cfg, grid,
                      setup.static.episode_end, setup.static.max_steps)
    out.update(_baseline_policies(found, nominal, cfg, grid, options))
    if "mpc" in options.names:
        out["mpc"] = lambda plant: _score(
            control.mpc(nominal, cfg, options.mpc_window, options.mpc_solver, plant=plant).rollout)
    return out


def _baseline_policies(found: dict, nominal: env.EnvParams, cfg: env.EnvConfig, grid, options: suite.Options) -> dict:
    """Name -> policy(plant) -> metrics of every baseline of ``found`` (:func:`suite.run` on the nominal
    model, one point), in :data:`suite.NAMES`'s order: what each computed on the nominal model (a
    schedule, a table, a value function, a level, gains), acting on the plant."""
    T_farm = farm.tank_temperature(nominal, options.tank_temperature)
    upper, percent = (jnp.asarray(x) for x in farm.check_table(options.farm_upper_g, options.farm_percent))
    rule = feedback.Rule(options.weigh_every, options.feedback_factor_max)

    def open_loop(result):
        f_plan, T_plan = jnp.asarray(result.rollout.f[0]), jnp.asarray(result.rollout.T[0])
        follow = lambda m, s: (m, f_plan[s.t], T_plan[s.t])  # noqa: E731
        return lambda plant: _score(evaluate.control_rollout(follow, None, plant, cfg)[0])

    def fine(result):
        solution = dp.FineSolution(w_grid=jnp.asarray(result.extra["w_grid"]),
                                   value=jnp.asarray(result.extra["value"][0]))
        return lambda plant: _score(dp.fine_rollout(solution, nominal, cfg, plant))

    def weighing(result):
        gains = feedback.Gains(*(jnp.asarray(result.extra[k][0]) for k in ("scale", "gain")))
        chart = feedback.Chart(upper, percent)
        return lambda plant: _score(feedback.rollout(nominal, cfg, chart, gains, rule, T_farm, plant))

    builders = {
        "oracle": open_loop,
        "dp": lambda r: _table_policy(r.extra["q"][0], cfg, grid),
        "table_search": lambda r: _table_policy(r.extra["q"][0], cfg, grid),
        "dp_fine": fine,
        "farm_table": lambda r: lambda plant: _score(farm.table_rollout(nominal, cfg, upper, percent, T_farm, plant)),
        "constant": lambda r: lambda plant: _score(
            farm.constant_rollout(nominal, cfg, jnp.asarray(r.extra["f"][0]), T_farm, plant)),
        "feedback": weighing,
        "inverse": lambda r: lambda plant: _score(inverse.rollout(nominal, cfg, plant)),
        "inverse_continuous": lambda r: lambda plant: _score(inverse.continuous_rollout(nominal, cfg, T_farm, plant)),
    }
    return {name: builders[name](found[name]) for name in suite.NAMES if name in found}


def evaluate_policies(
    setup: config.Setup, fns: dict, scenario: disturbance.Scenario, cages: int, seed: int, mpc_cages: int = 32,
    water: forcing.Forcing | None = None,
) -> tuple[dict[str, Outcome], env.EnvParams]:
    """Roll every policy of ``fns`` (from :func:`policies`) out on ``cages`` systems disturbed by
    ``scenario`` (drawn from ``seed``), in the run's water or ``water`` (a measured record, the
    disturbance on top of it); MPC on the first ``mpc_cages`` of them."""
    base = setup.params.env if water is None else setup.params.env._replace(forcing=water)
    plants = disturbance.draw(jax.random.PRNGKey(seed), base, scenario, cages, setup.static.env.system)
    out = {}
    for name, fn in fns.items():
        if name == "mpc" and mpc_cages == 0:
            continue
        subset = plants if name != "mpc" else jax.tree_util.tree_map(lambda x: x[:mpc_cages], plants)
        out[name] = _timed_over(fn, subset)
    return out, plants


def summarise(outcome: Outcome, target: float) -> dict:
    """Mean, std and percentiles of the reported metrics, and the share within 5 % of ``target``."""
    row = {"cages": outcome.cages, "seconds": outcome.seconds}
    for name in REPORTED:
        x = np.asarray(outcome.metrics[name], float)
        x = x[np.isfinite(x)]
        row[name] = (dict(mean=float(np.mean(x)), std=float(np.std(x)),
                          **{f"p{p}": float(v) for p, v in zip(PERCENTILES, np.percentile(x, PERCENTILES),
                                                              strict=True)})
                     if x.size else None)
        if name == "fcr" and x.size < outcome.cages:
            row["fcr_undefined_cages"] = int(outcome.cages - x.size)
    final = np.asarray(outcome.metrics["final_weight"], float)
    row["share_within_5pct"] = float(np.mean(np.abs(final - target) <= WITHIN * target))
    return row


def over_seeds(rows: dict[str, dict]) -> dict | None:
    """The learnt policies' (``..._seed<i>`` rows) figures over the seeds: the median over the
    seeds of each seed's median and 95th percentile MAPE, share within 5 % and median feed, with
    the smallest and largest seed's; None without learnt policies."""
    seeds = [r for name, r in rows.items() if name.rsplit("_", 1)[-1].startswith("seed")]
    if not seeds:
        return None
    figures = {"mape_p50": [r["mape"]["p50"] for r in seeds], "mape_p95": [r["mape"]["p95"] for r in seeds],
               "share_within_5pct": [r["share_within_5pct"] for r in seeds],
               "feed_p50": [r["total_food"]["p50"] for r in seeds]}
    return {"seeds": len(seeds), **{k: {"median": float(np.median(v)), "min": float(np.min(v)),
                                        "max": float(np.max(v))} for k, v in figures.items()}}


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
    seeds = over_seeds(rows)
    if seeds is not None:
        m, p95, share = seeds["mape_p50"], seeds["mape_p95"], seeds["share_within_5pct"]
        lines.append(f"  over the {seeds['seeds']} seeds (median, range): MAPE {m['median']:.2f} ({m['min']:.2f}-"
                     f"{m['max']:.2f}), 95th percentile {p95['median']:.1f}, within 5 % {100 * share['median']:.0f} % "
                     f"({100 * share['min']:.0f}-{100 * share['max']:.0f} %), feed {seeds['feed_p50']['median']:.0f} g")
    return "\n".join(lines)


def figure(outcomes: dict[str, Outcome], scenario: str, target: float | None = None):
    """MAPE and final weight distributions of every policy, side by side (box plots, log scales;
    the target final weight as a dashed line)."""
    import matplotlib.pyplot as plt

    names = list(outcomes)
    fig, axes = plt.subplots(1, 2, figsize=(12, 0.35 * len(names) + 2))
    for ax, metric, label in ((axes[0], "mape", "MAPE % (log scale)"),
                              (axes[1], "final_weight", "final weight g (log scale)")):
        data = [np.asarray(outcomes[n].metrics[metric], float) for n in names]
        ax.boxplot([d[np.isfinite(d)] for d in data], orientation="horizontal", whis=(5, 95), showfliers=False)
        ax.set_yticks(range(1, len(names) + 1), names)
        ax.set_xlabel(label)
        ax.set_xscale("log")
        if metric == "final_weight" and target is not None:
            ax.axvline(target, color="k", ls="--", lw=1)
    fig.suptitle(f"every policy on disturbed systems: disturbance={scenario} (boxes 25-75 %, whiskers 5-95 %)")
    fig.tight_layout()
    return fig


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
    the trained tables (seeds, S, A), or a deep learner's :class:`aquajax.deeprun.Policies`."""
    run_dir = Path(run_dir)
    cfg = run_config(run_dir)
    point = json.loads((run_dir / "metrics.json").read_text()).get("point") or {}
    setup = config.resolve(cfg)
    setup = setup._replace(params=config.apply_point(setup.params, point))
    if setup.deep is not None:
        from aquajax import deeprun

        return setup, deeprun.load(run_dir / deeprun.POLICY_FILE, setup)
    with np.load(run_dir / "q_tables.npz") as data:
        return setup, data["q"]


def load_tables(run_dir: Path, command: str) -> tuple[config.Setup, np.ndarray]:
    """:func:`load_run` of a tabular run; one-line ValueError naming ``command`` for a deep learner's."""
    setup, learnt = load_run(run_dir)
    if setup.deep is not None:
        raise ValueError(f"{run_dir} holds learner={setup.learner}'s networks; {command} reads a run's tables "
                         f"(learner={'|'.join(learners.NAMES)})")
    return setup, learnt


def run(run_dir: Path, scenario_name: str, overrides: dict, cages: int, seed: int, mpc_cages: int,
        unvisited: str | None = None, forcing_path: str | None = None) -> Path:
    """Evaluate a run's policies under a scenario; write robustness.json and .png; return the directory.

    ``unvisited``: the rule the tables deploy where training never went (:data:`aquajax.policy.RULES`);
    None: the run's ``evaluate.unvisited``. ``forcing_path``: a measured water record (the CSV of
    ``system.forcing_path``) the cages live in instead of the run's water, the scenario on top
    (``disturbance=none``: the record alone); the policies stay those of the run's nominal model.
    The results go to ``robustness/<scenario>`` (``robustness/<scenario>+<record's name>`` with a
    record)."""
    if scenario_name not in disturbance.NAMES:
        raise ValueError(f"unknown disturbance {scenario_name!r}; allowed: {list(disturbance.NAMES)}")
    if cages < 1 or mpc_cages < 0:
        raise ValueError(f"cages={cages} must be >= 1 and mpc_cages={mpc_cages} >= 0")
    scenario = config.scenario(scenario_name, overrides)  # composed as aquajax-train disturbance=<name> would
    if unvisited is not None and unvisited not in policy.RULES:
        raise ValueError(f"unvisited={unvisited!r} is unknown; allowed: {list(policy.RULES)}")
    setup, learnt = load_run(run_dir)
    water = None if forcing_path is None else measured_water(run_dir, forcing_path)
    if unvisited is not None and setup.deep is not None:
        raise ValueError(f"unvisited={unvisited} is a table's rule; {run_dir} holds learner={setup.learner}'s networks")
    setup = setup if unvisited is None else setup._replace(unvisited=unvisited)
    config.check_warm_start(setup, "unvisited")  # a warm-started table deploys its argmax
    if mpc_cages == 0:
        setup = setup._replace(baselines=setup.baselines._replace(
            names=tuple(n for n in setup.baselines.names if n != "mpc")))
    outcomes, _ = evaluate_policies(setup, policies(setup, learnt), scenario, cages, seed, mpc_cages, water)
    target = float(np.asarray(setup.params.env.w_ref)[setup.static.env.horizon])
    rows = {name: summarise(o, target) for name, o in outcomes.items()}
    label = scenario_name if forcing_path is None else f"{scenario_name}+{Path(forcing_path).stem}"
    where = Path(run_dir) / "robustness" / label
    where.mkdir(parents=True, exist_ok=True)
    payload = {"scenario": scenario._asdict(), "forcing": forcing_path, "cages": cages, "seed": seed,
               "target_final_weight": target, "unvisited": setup.unvisited, "policies": rows,
               "over_seeds": over_seeds(rows)}
    (where / "robustness.json").write_text(json.dumps(payload, indent=2) + "\n")
    import matplotlib

    matplotlib.use("Agg")
    from aquajax import plots

    plots.save(figure(outcomes, scenario_name, target), where / "robustness.png")
    print(table(rows, label))
    print(f"[aquajax] wrote {where / 'robustness.json'} and robustness.png")
    return where


def _parse(argv: list[str] | None):
    parser = argparse.ArgumentParser(
        prog="aquajax-robustness",
        description="Every policy of a finished run on many disturbed cages or tanks.",
        epilog="example: aquajax-robustness outputs/2026-12-14/06-30-00 disturbance=all cages=4096 seed=0; "
               "override a scenario's value with disturbance.<field>=value (see conf/disturbance/).")
    parser.add_argument("run_dir", type=Path, help="a finished aquajax-train run directory (or a point_NNN/ of a grid)")
    parser.add_argument("settings", nargs="*", help="disturbance=NAME cages=N seed=S mpc_cages=M "
                        "unvisited=nearest|argmax forcing=WATER.csv disturbance.FIELD=V")
    args = parser.parse_args(argv)
    opts = settings.key_values(args.settings, ("disturbance", "cages", "seed", "mpc_cages", "unvisited", "forcing"),
                               ("disturbance.",))
    fields = {k.split(".", 1)[1]: settings.number(opts, k, float) for k in opts if k.startswith("disturbance.")}
    numbers = {k: settings.number(opts, k, int, default) for k, default in (("cages", 4096), ("seed", 0),
                                                                              ("mpc_cages", 32))}
    return args.run_dir, opts.get("disturbance", "all"), fields, dict(numbers, unvisited=opts.get("unvisited"),
                                                                      forcing=opts.get("forcing"))


def main(argv: list[str] | None = None) -> None:
    try:
        run_dir, name, fields, n = _parse(argv)
        run(run_dir, name, fields, n["cages"], n["seed"], n["mpc_cages"], n["unvisited"], n["forcing"])
    except ValueError as err:
        print(f"aquajax-robustness: error: {err}", file=sys.stderr)
        sys.exit(2)


if __name__ == "__main__":
    main()
