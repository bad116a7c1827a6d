"""Every policy of a run on many disturbed cages (or tanks), in one ``vmap`` each: distributions, not one run.

The policies are the run's (each seed's deployed Q-table acting on the weight measured each day,
or a deep learner's deterministic networks) and the baselines recomputed on the run's nominal
model (:mod:`aquajax.baselines.suite`), each rolled out on the same disturbed systems
(:mod:`aquajax.sim.disturbance`); MPC, an optimisation every day for every cage, on the first
``mpc_cages`` of them. ``summarise`` gives a policy's mean, std and 5/25/50/75/95 % percentiles
of MAPE, final weight, feed and FCR, and the share of cages within 5 % of the target.
"""

from __future__ import annotations

import time
from functools import partial
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from aquajax import config
from aquajax.baselines import control, dp, farm, feedback, inverse, suite
from aquajax.evaluation import evaluate, metrics, shielding
from aquajax.sim import disturbance, env, forcing, growth
from aquajax.tabular import policy, qlearning

PERCENTILES = (5, 25, 50, 75, 95)


REPORTED = ("mape", "final_weight", "total_food", "fcr")


WITHIN = 0.05  # a cage "reaches the target" when its final weight is within 5 % of the reference's

SHIELD_SUFFIX = "_shield"  # a shielded policy's family: q_shield_seed<i> (tables), <learner>_shield_seed<i> (networks)
SHIELDED = "q" + SHIELD_SUFFIX  # the shielded tables' rows: q_shield_seed<i>


class Shield(NamedTuple):
    """The shield around each table (:mod:`aquajax.evaluation.shielding`), as aquajax-advise deploys it."""

    band: float = shielding.BAND  # relative distance to the reference allowed at the next weighing
    every: int = shielding.EVERY  # steps between the weighings it checks against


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
    """A trained table's action in every state (S,): :func:`aquajax.tabular.policy.deployed` under
    ``setup.unvisited`` (``model``: the one-step inverse on the run's nominal model where training never went)."""
    cfg, grid = setup.static.env, setup.static.grid
    model = inverse.state_actions(setup.params.env, cfg, grid) if setup.unvisited == "model" else None
    return policy.deployed(jnp.asarray(q), initial_table(setup), grid, setup.unvisited, model)


def _learnt_policy(q: np.ndarray, setup: config.Setup):
    """A trained table's deployed policy acting on the weight measured each day."""
    actions = deployed_actions(q, setup)
    return lambda plant: _score(evaluate.policy_rollout(actions, plant, setup.static.env, setup.static.grid))


def policies(setup: config.Setup, learnt, options: suite.Options | None = None, shield: Shield | None = None) -> dict:
    """Name -> jitted function(plants, leaves (N, ...)) -> metrics dict (N,), for every policy of a run.

    ``learnt``: (seeds, S, A) trained tables, or a deep learner's :class:`aquajax.experiment.deeprun.Policies`
    (each seed's deterministic policy, observing the cage it is in). The baselines of
    ``options.names`` are recomputed on the setup's nominal model first (once; reuse the result
    across scenarios). With ``shield``, each table also deployed inside it (``q_shield_seed<i>``,
    falling back to the fine DP solved on the nominal model), and each network
    (``<learner>_shield_seed<i>``: its controls kept while they stay in the band, else the fine DP's).
    """
    # MPC's L-BFGS solves go one system after the other: batched, their nested while loops run every
    # system until the slowest is done, several times slower (aquajax.baselines.suite).
    return {name: jax.jit(partial(jax.lax.map, fn) if name == "mpc" else jax.vmap(fn))
            for name, fn in _policies(setup, learnt, options, shield).items()}


def _deep_policies(setup: config.Setup, found, fallback=None, shield: Shield | None = None) -> dict:
    """``<learner>_seed<i>`` -> each seed's deterministic deep policy on a plant; with ``shield``
    also ``<learner>_shield_seed<i>``, the same inside it, predicting with the nominal model."""
    from aquajax.learners.deep import deeprl

    nominal, cfg = setup.params.env, setup.static.env

    def one(i):
        params = jax.tree_util.tree_map(lambda x: x[i], found.params)
        return lambda plant: _score(deeprl.rollout(found.algo, params, found.fish, plant))

    def shielded(i):
        params = jax.tree_util.tree_map(lambda x: x[i], found.params)

        def on(plant):  # the network observes its own cage; the shield predicts with the nominal model
            rule = shielding.band_rule(deeprl.controls_rule(found.algo, params, found.fish, plant), fallback, nominal,
                                       cfg, shield.every, shield.band)
            return _score(evaluate.control_rollout(lambda memory, state: (memory, *rule(state)[:2]), None, plant,
                                                   cfg)[0])

        return on

    out = {f"{setup.learner}_seed{i}": one(i) for i in range(setup.seeds)}
    if shield is not None:
        out.update({f"{setup.learner}{SHIELD_SUFFIX}_seed{i}": shielded(i) for i in range(setup.seeds)})
    return out


def _shielded_policy(q: np.ndarray, setup: config.Setup, fallback, shield: Shield):
    """A trained table's deployed policy inside the shield, acting on the weight measured each day."""
    actions, table = deployed_actions(q, setup), jnp.asarray(q)
    nominal, cfg, grid = setup.params.env, setup.static.env, setup.static.grid
    return lambda plant: _score(shielding.rollout(table, actions, fallback, nominal, plant, cfg, grid, shield.band,
                                                  shield.every))


def _policies(setup: config.Setup, learnt, options: suite.Options | None, shield: Shield | None) -> dict:
    options = setup.baselines if options is None else options
    nominal, cfg, grid = setup.params.env, setup.static.env, setup.static.grid
    shielded = shield is not None
    solved = tuple(n for n in options.names if n != "mpc")
    solved += (shielding.FALLBACK,) if shielded and shielding.FALLBACK not in solved else ()
    found = suite.run(options._replace(names=solved),
                      jax.tree_util.tree_map(lambda x: jnp.asarray(x)[None], nominal),
                      jnp.asarray(setup.params.agent.gamma)[None], cfg, grid,
                      setup.static.episode_end, setup.static.max_steps)
    fallback = dp.fine_rule(suite.fine_solution(found[shielding.FALLBACK]), nominal, cfg) if shielded else None
    if setup.deep is not None:
        out = _deep_policies(setup, learnt, fallback, shield)
    else:
        tables = np.asarray(learnt)
        out = {f"q_seed{i}": _learnt_policy(q, setup) for i, q in enumerate(tables)}
        if shielded:
            out.update({f"{SHIELDED}_seed{i}": _shielded_policy(q, setup, fallback, shield)
                        for i, q in enumerate(tables)})
    found = {name: result for name, result in found.items() if name in options.names}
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
        return lambda plant: _score(dp.fine_rollout(suite.fine_solution(result), nominal, cfg, plant))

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


def with_truth(params: env.EnvParams, truth: growth.Coefficients | None) -> env.EnvParams:
    """``params`` whose fish grow by ``truth`` (float32 leaves; of any growth model); ``params``
    itself for None."""
    if truth is None:
        return params
    return params._replace(growth=jax.tree_util.tree_map(lambda x: jnp.asarray(x, jnp.float32), truth))


def evaluate_policies(
    setup: config.Setup, fns: dict, scenario: disturbance.Scenario, cages: int, seed: int, mpc_cages: int = 32,
    water: forcing.Forcing | None = None, truth: growth.Coefficients | None = None,
) -> tuple[dict[str, Outcome], env.EnvParams]:
    """Roll every policy of ``fns`` (from :func:`policies`) out on ``cages`` systems disturbed by
    ``scenario`` (drawn from ``seed``), in the run's water or ``water`` (a measured record, the
    disturbance on top of it); MPC on the first ``mpc_cages`` of them. ``truth``: the growth
    coefficients the fish grow by (the scenario's draws on top); the policies still plan with the
    run's (``fns`` were made from ``setup``)."""
    base = setup.params.env if water is None else setup.params.env._replace(forcing=water)
    plants = disturbance.draw(jax.random.PRNGKey(seed), with_truth(base, truth), scenario, cages,
                              setup.static.env.system)
    out = {}
    for name, fn in fns.items():
        if name == "mpc" and mpc_cages == 0:
            continue
        subset = plants if name != "mpc" else jax.tree_util.tree_map(lambda x: x[:mpc_cages], plants)
        out[name] = _timed_over(fn, subset)
    return out, plants


def poor_water_share(plants: env.EnvParams, horizon: int) -> float:
    """The share of the disturbed systems ``plants`` (leaves (N, ...)) whose water leaves their
    fish little to grow on: the median over the culture days of
    :func:`aquajax.sim.growth.water_factor` below :data:`aquajax.sim.growth.NEAR_ZERO_GROWTH`."""
    def median(p: env.EnvParams):
        w = p.forcing
        return jnp.median(growth.water_factor(w.T, w.DO, w.UIA, p.growth)[:horizon])

    return float(np.mean(np.asarray(jax.vmap(median)(plants)) < growth.NEAR_ZERO_GROWTH))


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


def family(name: str) -> str | None:
    """The family of a learnt policy's row (``q`` for ``q_seed3``, ``q_shield`` for
    ``q_shield_seed3``, ``ppo`` for ``ppo_seed0``, ``ppo_shield`` for ``ppo_shield_seed0``); None
    for a baseline's."""
    head, _, tail = name.rpartition("_seed")
    return head if head and tail.isdigit() else None


def over_seeds(rows: dict[str, dict], shielded: bool = False) -> dict | None:
    """The learnt policies' (``..._seed<i>`` rows; ``shielded``: the shielded tables') figures over
    the seeds: the median over the seeds of each seed's median and 95th percentile MAPE, share
    within 5 % and median feed, with the smallest and largest seed's; None without such rows."""
    seeds = [r for name, r in rows.items()
             if family(name) is not None and family(name).endswith(SHIELD_SUFFIX) == shielded]
    if not seeds:
        return None
    figures = {"mape_p50": [r["mape"]["p50"] for r in seeds], "mape_p95": [r["mape"]["p95"] for r in seeds],
               "share_within_5pct": [r["share_within_5pct"] for r in seeds],
               "feed_p50": [r["total_food"]["p50"] for r in seeds]}
    return {"seeds": len(seeds), **{k: {"median": float(np.median(v)), "min": float(np.min(v)),
                                        "max": float(np.max(v))} for k, v in figures.items()}}
