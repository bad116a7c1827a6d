"""Whole seasons on simulated farms the strategies do not know (``aquajax-farms``' library).

Each farm's true coefficients, stocking weight and water are a disturbance draw; the farmer sees
the fish only through sampled weighings, gives rations in grams on its estimate, and every
strategy (the tables as they deploy, shielded, learning or re-solved across seasons; a deep learner's
networks, alone and shielded; MPC nominal and recalibrated; the yardsticks) is judged on the last
season. The command's docstring
(:mod:`aquajax.commands.farms`) describes the strategies and settings.
"""

from __future__ import annotations

import math
import time
from functools import cache, partial
from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from aquajax import config
from aquajax.baselines import dp, farm, feedback, inverse, suite
from aquajax.evaluation import metrics, shielding
from aquajax.experiment import robustness
from aquajax.farm import advice, calibrate, online, records
from aquajax.ranges import at_least, within
from aquajax.sim import disturbance, env, growth
from aquajax.tabular import discretise, policy

Array = jax.Array


TABLES = ("table", "table_shield", "table_online", "table_online_shield", "table_dyna", "table_dyna_shield",
          "table_replan", "table_replan_shield")
NETWORKS = ("network", "network_shield")  # a deep learner's run: each farm's seed's network, alone and shielded
MODEL_BASED = ("mpc", "mpc_recalibrated", "feedback", "inverse", "inverse_recalibrated", "inverse_bias", "dp_fine")
STRATEGIES = (*TABLES, *NETWORKS, *MODEL_BASED)
LEARNING = ("table_online", "table_online_shield", "table_dyna", "table_dyna_shield")  # tables learning at weighings
REPLANNED = ("table_replan", "table_replan_shield")  # tables re-solved on the farm's refitted model after each season
SEASONAL = (*LEARNING, *REPLANNED)  # strategies that go on from season to season (the others restart each season)
RECALIBRATED = ("mpc_recalibrated", "inverse_recalibrated")  # act on the model refitted every `recalibrate` days
REFITTED = (*RECALIBRATED, *REPLANNED)  # strategies that refit the farm's model (and count the refits refused)
SOLVED_FIRST = ("feedback", "dp_fine")  # strategies whose baseline is solved on the nominal model first
BIASED = ("inverse_bias",)  # plan and estimate with the model's growth times a bias learnt from the weighings
BIAS_RANGE = (0.25, 4.0)  # the learnt bias, and each weighing's ratio of seen to expected growth, kept in it


class Options(NamedTuple):
    """The simulated farms and how they are run (the command's settings)."""

    farms: int = 64
    seed: int = 0  # the farms' draws and the weighings' noise
    every: int = 7  # days between weighings (stocking day 0 is one)
    n_weighed: int = 50  # fish weighed at each weighing
    cv: float = 0.15  # coefficient of variation of the fish weights in a cage
    band: float = shielding.BAND  # the shield's band: relative distance to the reference at the next weighing
    recalibrate: int = 28  # days between two calibrations of the RECALIBRATED strategies
    refit: tuple[str, ...] | None = None  # the coefficients they and REPLANNED refit (None: the model's default)
    mpc_farms: int = 16  # farms the two MPC strategies run on (the first ones)
    measured_water: bool = True  # the estimate between weighings steps the model in the day's measured water
    alpha: float | None = None  # online learning's step; None: the run's agent.alpha
    seasons: int = 1  # seasons the SEASONAL strategies go through (each farm keeps its table); the last is judged
    bias_step: float = 0.05  # BIASED: each weighing moves the bias by (seen / expected growth) ** bias_step
    unvisited: str | None = None  # what a table deploys where nothing was learnt (policy.RULES); None: the run's
    strategies: tuple[str, ...] | None = None  # None: every strategy of the run (its tables' or its networks') and
    # every yardstick
    truth: str | None = None  # the growth preset the farms' fish grow by (growth.PRESETS); None: the run's model


class Farm(NamedTuple):
    """One farm's season so far (a ``lax.scan`` carry; leaves get a leading farm axis)."""

    fish: env.EnvState  # the true fish
    w_hat: Array  # (), the farmer's estimate of the mean weight, g
    last: feedback.Weighing  # the latest weighing: its mean (g) and step
    grams: Array  # (every,), the rations since the latest weighing, g per fish (slot t % every)
    temps: Array  # (every,), the temperatures on those days, degC
    q: Array  # (S, A), the farm's table ((1, 1) for strategies without one)
    actions: Array  # (S,), the action the table deploys in each state
    key: Array  # PRNG key of the weighings
    policy: Any = ()  # the farm's network (deeprl.policy_of's leaves) for NETWORKS, else empty
    bias: Any = 1.0  # () float32: BIASED strategies' growth bias (1: the model's growth)


class Day(NamedTuple):
    """What one step of a season leaves on record (leaves get leading farm and day axes)."""

    w: Array  # the true weight after the step, g
    ration: Array  # the feed given, g per fish (the fish eat at most their maximal ration of it)
    w_hat: Array  # the estimate the decision was made on, g
    T: Array  # the water's temperature (a tank's: the chosen one), degC
    DO: Array  # mg/l
    UIA: Array  # mg/l
    weighed: Array  # the weighing's mean at the end of the step, g (NaN without one)
    weight_sd: Array  # the standard deviation of the fish weighed, g (NaN without one)
    shield: Array  # int32: -1 without a shield, else :data:`aquajax.evaluation.shielding.KINDS`' index


# The numbers of Options and the values each may take, written once (aquajax-farms' settings read them).
OPTION_RULES = {"farms": at_least(1), "seed": at_least(0), "every": at_least(1, " days"), "n_weighed": at_least(2),
                "cv": within(0, 1, "[)"), "band": within(0, 1, "()"), "recalibrate": at_least(1, " days"),
                "mpc_farms": at_least(0), "alpha": within(0, 1, "(]"), "seasons": at_least(1),
                "bias_step": within(0, 1, "(]")}


def check(options: Options, setup: config.Setup | None = None) -> None:
    """Raise ValueError (one line, naming the setting) on settings the simulation cannot use
    (with ``setup``: on this run too)."""
    for name, rule in OPTION_RULES.items():
        value = getattr(options, name)
        if value is not None and not rule.ok(value):
            raise ValueError(f"{name}={value!r} is out of range; allowed: {rule.allowed}")
    fittable = calibrate.FITTABLE if setup is None else growth.model_of(setup.params.env.growth).FITTABLE
    if options.refit is not None and (not options.refit or any(name not in fittable for name in options.refit)):
        raise ValueError(f"refit={','.join(options.refit)}: refit at least one of {','.join(fittable)}")
    if options.unvisited is not None and options.unvisited not in policy.RULES:
        raise ValueError(f"unvisited={options.unvisited!r} is unknown; allowed: {list(policy.RULES)}")
    if options.truth is not None and options.truth not in growth.PRESETS:
        raise ValueError(f"truth={options.truth!r} is unknown; allowed: {sorted(growth.PRESETS)}")
    unknown = [s for s in options.strategies or () if s not in STRATEGIES]
    if unknown or options.strategies == ():
        raise ValueError(f"strategies={','.join(unknown)} unknown; allowed: {','.join(STRATEGIES)}")
    if setup is not None:
        strategies_of(setup, options)
    step_days = 1.0 if setup is None else float(np.asarray(setup.params.env.step_days))
    if step_days != 1.0:
        raise ValueError(f"the run decides every env.step_days={step_days:g} days; simulated farms need "
                         f"daily decisions")


def strategies_of(setup: config.Setup, options: Options) -> tuple[str, ...]:
    """The strategies simulated on ``setup``'s run: ``options.strategies``, or (None) the run's own
    policies' (:data:`TABLES` of a tabular run, :data:`NETWORKS` of a deep learner's) and every
    yardstick; ValueError (one line) for a strategy of the other kind of run."""
    own, other = (NETWORKS, TABLES) if setup.deep is not None else (TABLES, NETWORKS)
    if options.strategies is None:
        return tuple(s for s in STRATEGIES if s not in other)
    wrong = [s for s in options.strategies if s in other]
    if wrong:
        kind = f"learner={setup.learner}'s networks" if setup.deep is not None else "tables"
        raise ValueError(f"strategies={','.join(wrong)}: the run holds {kind}; its own strategies: {','.join(own)}")
    return options.strategies


def weigh(key: Array, w: Array, n: int, cv: float) -> tuple[Array, Array]:
    """(mean, standard deviation) g of ``n`` fish of mean weight ``w`` g, log-normal with
    coefficient of variation ``cv``."""
    sigma = math.sqrt(math.log1p(cv**2))
    fish = w * jnp.exp(sigma * jax.random.normal(key, (n,)) - 0.5 * sigma**2)
    return fish.mean(), fish.std(ddof=1)


def _rules(setup: config.Setup, found: dict, band: float, networks=None):
    """Name -> decide(farm, estimated state, model) -> (f, T, shield kind) of every strategy
    (``networks``: a deep learner's :class:`aquajax.experiment.deeprun.Policies`, for :data:`NETWORKS`)."""
    cfg, grid, options = setup.static.env, setup.static.grid, setup.baselines
    fallback = (dp.fine_rule(suite.fine_solution(found[shielding.FALLBACK]), setup.params.env, cfg)
                if shielding.FALLBACK in found else None)
    none = jnp.int32(-1)

    def table(carry: Farm, state, model):
        return (*env.controls(carry.actions[discretise.state_index(state.w, state.t, grid)], state, model, cfg), none)

    def shielded(carry: Farm, state, model):
        every = carry.grams.shape[0]
        s = discretise.state_index(state.w, state.t, grid)
        n = shielding.steps_to_weighing(state.t, every, cfg.horizon)
        f, T, kind, _ = shielding.controls(carry.q[s], carry.actions[s], state, fallback, model, cfg, every,
                                           n, model.w_ref[state.t + n], band)
        return f, T, kind.astype(jnp.int32)

    def mpc(carry, state, model):
        return (*advice.mpc_rule(model, cfg, options)(state), none)

    def weighing(carry: Farm, state, model):
        result = found["feedback"]
        gains = feedback.Gains(*(jnp.asarray(result.extra[k][0]) for k in ("scale", "gain")))
        chart = feedback.Chart(*(jnp.asarray(x) for x in farm.check_table(options.farm_upper_g, options.farm_percent)))
        grams = feedback.ration(carry.last, state.t, chart, model.w_ref, gains, options.feedback_factor_max)
        return farm.ration_level(grams, state.w, model), farm.tank_temperature(model, options.tank_temperature), none

    def one_step(carry, state, model):
        return (*env.controls(inverse.grid_action(state, model, cfg), state, model, cfg), none)

    def biased(carry: Farm, state, model):
        return (*env.controls(inverse.grid_action(state, model, cfg, carry.bias), state, model, cfg), none)

    def fine(carry, state, model):
        return (*fallback(state), none)

    def network_rule(carry: Farm, model):  # the network observes the estimate in the model's water
        from aquajax.learners.deep import deeprl

        return deeprl.controls_rule(networks.algo, carry.policy, networks.fish, model)

    def network(carry: Farm, state, model):
        return (*network_rule(carry, model)(state), none)

    def network_shielded(carry: Farm, state, model):
        every = carry.grams.shape[0]
        f, T, kind = shielding.band_rule(network_rule(carry, model), fallback, model, cfg, every, band)(state)
        return f, T, kind.astype(jnp.int32)

    return {"network": network, "network_shield": network_shielded,
            "table": table, "table_shield": shielded, "table_online": table, "table_online_shield": shielded,
            "table_dyna": table, "table_dyna_shield": shielded, "table_replan": table, "table_replan_shield": shielded,
            "mpc": mpc, "mpc_recalibrated": mpc, "feedback": weighing, "inverse": one_step,
            "inverse_recalibrated": one_step, "inverse_bias": biased, "dp_fine": fine}


def learnt_bias(bias: Array, last_w: Array, expected_w: Array, weighed_w: Array, step: float) -> Array:
    """A growth bias after a weighing: ``bias`` times (the growth the weighing shows since the last
    one, ``weighed_w - last_w``, over the growth the biased model expected, ``expected_w - last_w``)
    to the power ``step``, the ratio and the result kept in :data:`BIAS_RANGE`."""
    low, high = BIAS_RANGE
    expected = expected_w - last_w
    ratio = jnp.where(expected > 0, (weighed_w - last_w) / jnp.where(expected > 0, expected, 1.0), 1.0)
    return jnp.clip(bias * jnp.clip(ratio, low, high) ** step, low, high)


def _day(carry: Farm, t: Array, plant: env.EnvParams, model: env.EnvParams, decide, learns: str | None,
         setup: config.Setup, options: Options, alpha: float, biased: bool = False):
    """Day ``t`` of a farm: decide on the estimate, feed the true fish, step the estimate, weigh if
    due (and then learn, for the learning tables: ``learns`` "online", Q-learning on the logged days,
    or "dyna", :func:`aquajax.farm.online.model_update` on them; ``biased``: the estimate's growth
    scaled by the farm's bias, learnt at each weighing by :func:`learnt_bias`). ``t`` is the scan's
    day, the same for every farm, so the weighing and the learning are a ``lax.cond`` that runs on
    weighing days only, vmapped or not."""
    cfg, every, fish = setup.static.env, options.every, carry.fish
    estimate = fish._replace(w=carry.w_hat)
    f, T, kind = decide(carry, estimate, model)
    grams = growth.daily_ration(carry.w_hat, f, model.growth)
    if cfg.system == "cage":  # the water, not the farmer, sets a cage's temperature
        T = env.exogenous_temperature(fish, plant)
    eaten = jnp.clip(grams / growth.daily_ration(fish.w, 1.0, plant.growth), 0.0, 1.0)
    _, fish_next, _, _, _ = env.apply_controls(fish, eaten, T, plant, cfg)
    believed = model._replace(forcing=plant.forcing) if options.measured_water else model
    _, guess, _, _, _ = env.apply_controls(estimate, f, T, believed, cfg)
    if biased:
        guess = guess._replace(w=carry.w_hat + carry.bias * (guess.w - carry.w_hat))
    grams_log, temps_log = carry.grams.at[t % every].set(grams), carry.temps.at[t % every].set(T)
    key, sub = jax.random.split(carry.key)
    due = (t + 1) % every == 0
    nothing = jnp.full((), jnp.nan, jnp.float32)
    mean, sd = jax.lax.cond(due, lambda: weigh(sub, fish_next.w, options.n_weighed, options.cv),
                            lambda: (nothing, nothing))
    q, actions = carry.q, carry.actions
    if learns:
        def learn():
            ws = carry.last.w * (mean / carry.last.w) ** (jnp.arange(every + 1) / every)  # log-linear in between
            days = t + 1 - every + jnp.arange(every)
            step, gamma = jnp.float32(alpha), jnp.float32(setup.params.agent.gamma)
            if learns == "dyna":
                learnt = online.model_update(q, ws[:-1], ws[1:], days, grams_log, temps_log, step, gamma, believed,
                                             cfg, setup.static.grid, robustness.initial_table(setup))
            else:
                logged = online.days_logged(ws[:-1], ws[1:], days, grams_log, temps_log, setup.params.env, cfg,
                                            setup.static.grid)
                learnt = online.update(q, logged, step, gamma)
            return learnt, robustness.deployed_actions(learnt, setup)

        q, actions = jax.lax.cond(due, learn, lambda: (q, actions))
    DO, UIA = env.water(fish, plant)
    day = Day(w=fish_next.w, ration=grams, w_hat=carry.w_hat, T=T, DO=DO, UIA=UIA, weighed=mean, weight_sd=sd,
              shield=kind)
    bias = carry.bias
    if biased:
        bias = jnp.where(due, learnt_bias(bias, carry.last.w, guess.w, mean, options.bias_step), bias)
    last = feedback.Weighing(w=jnp.where(due, mean, carry.last.w), t=jnp.where(due, fish_next.t, carry.last.t))
    carry = Farm(fish=fish_next, w_hat=jnp.where(due, mean, guess.w), last=last, grams=grams_log, temps=temps_log,
                 q=q, actions=actions, key=key, policy=carry.policy, bias=bias)
    return carry, day


def stocked(key: Array, plant: env.EnvParams, q: Array, actions: Array, options: Options,
            policy: Any = ()) -> tuple[Farm, Array]:
    """A farm on stocking day, its fish weighed (the estimate is that weighing); and the weighing's
    standard deviation, g."""
    _, fish = env.reset(None, plant)
    key, sub = jax.random.split(key)
    mean, sd = weigh(sub, fish.w, options.n_weighed, options.cv)
    zeros = jnp.zeros(options.every, jnp.float32)
    return Farm(fish=fish, w_hat=mean, last=feedback.Weighing(w=mean, t=jnp.int32(0)), grams=zeros, temps=zeros,
                q=q, actions=actions, key=key, policy=policy, bias=jnp.float32(1.0)), sd


def _segment(name: str, setup: config.Setup, rules: dict, options: Options, alpha: float, length: int):
    """A jitted function (farms, plants, models, first day) -> (farms, days (N, length)) running
    ``length`` days of strategy ``name`` on every farm (MPC one farm after the other)."""
    learns = None if name not in LEARNING else name.split("_")[1]  # "online" or "dyna"
    day = partial(_day, decide=rules[name], learns=learns, setup=setup, options=options, alpha=alpha,
                  biased=name in BIASED)

    def one(carry, plant, model, start):
        return jax.lax.scan(lambda c, t: day(c, t, plant, model), carry, start + jnp.arange(length, dtype=jnp.int32))

    if name.startswith("mpc"):
        return jax.jit(lambda carry, plants, models, start: jax.lax.map(lambda x: one(*x, start),
                                                                        (carry, plants, models)))
    return jax.jit(jax.vmap(one, in_axes=(0, 0, 0, None)))


def farm_records(first: tuple[float, float], days: Day, first_day: int, n_weighed: int, label: str) -> records.Records:
    """One farm's records so far (its stocking weighing ``first`` (mean, sd) g and ``days``, (t,)
    NumPy leaves), as :func:`aquajax.farm.records.load` would read them from its CSV."""
    t = len(days.w)
    weighed = np.concatenate([[True], np.isfinite(days.weighed)])
    weight = np.concatenate([[first[0]], days.weighed])
    sd = np.concatenate([[first[1]], days.weight_sd])
    se = np.where(sd > 0, sd, np.nan) / math.sqrt(n_weighed)  # identical fish (cv 0) give no error to weight by
    last = lambda x: np.append(x, x[-1])  # noqa: E731  (the last day's water: the day before's)
    return records.Records(day=first_day + np.arange(t + 1), feed_g=np.append(days.ration, 0.0), weighed=weighed,
                           weight=np.where(weighed, weight, np.nan), weight_se=np.where(weighed, se, np.nan),
                           water={"temperature": last(days.T), "DO": last(days.DO), "UIA": last(days.UIA)}, path=label)


def recalibrated(models: env.EnvParams, firsts: np.ndarray, days: Day, setup: config.Setup,
                 options: Options) -> tuple[env.EnvParams, int]:
    """``models`` (N farms) with ``options.refit`` refitted to each farm's records so far
    (:func:`aquajax.farm.calibrate.calibrate` from the run's nominal coefficients, the ones it cannot
    identify held there); a farm whose records the fit rejects keeps its model. And how many
    were rejected."""
    base = type(setup.params.env.growth)(*(float(x) for x in setup.params.env.growth))
    first_day = int(np.asarray(setup.reference.day)[0])
    refit = options.refit or growth.model_of(base).CALIBRATED
    fit = calibrate.Options(fit=refit, preset=growth.presets_of(base)[0])
    fitted = {name: np.asarray(getattr(models.growth, name), np.float32).copy() for name in refit}
    horizon = setup.static.env.horizon
    shape = (horizon + 1, horizon // options.every + 1)  # one compiled fit for every month's records
    rejected = 0
    for i in range(len(firsts)):
        rec = farm_records(tuple(firsts[i]), jax.tree_util.tree_map(lambda x, i=i: np.asarray(x[i], float), days),
                           first_day, options.n_weighed, f"simulated farm {i}")
        try:
            result = calibrate.calibrate(rec, fit, base=base, padded_to=shape)
        except ValueError:
            rejected += 1
            continue
        for name in fitted:
            fitted[name][i] = result["coefficients"][name]["used"]
    return models._replace(growth=models.growth._replace(**{k: jnp.asarray(v) for k, v in fitted.items()})), rejected


def replanned(actions: Array, firsts: np.ndarray, days: Day, plants: env.EnvParams, setup: config.Setup,
              options: Options) -> tuple[Array, env.EnvParams, int]:
    """:data:`REPLANNED`'s step between two seasons: each farm's coefficients refitted to the season's
    records (:func:`recalibrated`), then its table's actions (N, S) improved by table search
    (:func:`aquajax.baselines.dp.search_table`, ``baselines.search_sweeps`` passes, starting from
    them) on that model, stocked at the farm's stocking weighing, in the water the season logged
    (a simulated farm's water is the same each season). Returns the actions, the refitted models
    (the next season estimates, shields and acts on them) and how many refits the calibration refused."""
    fitted, rejected = recalibrated(env.repeated(setup.params.env, len(firsts)), firsts, days, setup, options)
    plan = fitted._replace(forcing=plants.forcing, w0=jnp.asarray(firsts[:, 0], jnp.float32))
    search = _searcher(setup.static.env, setup.static.grid, setup.baselines.search_sweeps)
    return search(plan, actions), fitted, rejected


@cache
def _searcher(cfg: env.EnvConfig, grid: discretise.Discretiser, sweeps: int):
    """Table search on N farms' models at once: jitted (models, actions (N, S)) -> actions (N, S)."""
    return jax.jit(jax.vmap(lambda p, a: dp.search_table(a, p, cfg, grid, sweeps)))


def _lengths(name: str, options: Options, horizon: int) -> list[int]:
    """The season's segments: the days between two recalibrations, else the whole season."""
    if name not in RECALIBRATED:
        return [horizon]
    cuts = list(range(options.recalibrate, horizon, options.recalibrate))
    return [b - a for a, b in zip([0, *cuts], [*cuts, horizon], strict=True)]


def _season(name: str, keys: Array, plants: env.EnvParams, q: Array, actions: Array, setup: config.Setup,
            rules: dict, options: Options, alpha: float,
            policy: Any = (), models: env.EnvParams | None = None) -> tuple[Farm, Day, np.ndarray, env.EnvParams, int]:
    """One season of strategy ``name`` on ``plants`` (N farms; ``policy``: each farm's network, for
    :data:`NETWORKS`; ``models``: the farms' models it estimates and plans with, None: the run's
    nominal one): the last day's farms, the days (N, horizon) NumPy leaves, the stocking
    weighings (N, 2: mean, sd), the final models and how many refits the calibration refused."""
    n, horizon = len(keys), setup.static.env.horizon
    carry, sd = jax.vmap(partial(stocked, options=options))(keys, plants, q, actions, policy=policy)
    firsts = np.stack([np.asarray(carry.w_hat), np.asarray(sd)], axis=1)
    models = env.repeated(setup.params.env, n) if models is None else models
    lengths = _lengths(name, options, horizon)
    run = {length: _segment(name, setup, rules, options, alpha, length) for length in set(lengths)}
    pieces, refused = [], 0
    for i, length in enumerate(lengths):
        carry, days = run[length](carry, plants, models, jnp.int32(sum(lengths[:i])))
        pieces.append(jax.tree_util.tree_map(np.asarray, days))
        if i < len(lengths) - 1:
            so_far = jax.tree_util.tree_map(lambda *x: np.concatenate(x, axis=1), *pieces)
            models, rejected = recalibrated(models, firsts, so_far, setup, options)
            refused += rejected
    return carry, jax.tree_util.tree_map(lambda *x: np.concatenate(x, axis=1), *pieces), firsts, models, refused


def _scores(days: Day, plants: env.EnvParams, setup: config.Setup) -> dict:
    w = np.concatenate([np.asarray(plants.w0, float)[:, None], days.w], axis=1)
    found = metrics.summary(jnp.asarray(w), setup.params.env.w_ref[: setup.static.env.horizon + 1],
                            jnp.asarray(days.ration))
    return {k: np.asarray(v) for k, v in found.items()}


def simulate(setup: config.Setup, learnt, scenario: disturbance.Scenario,
             options: Options) -> tuple[dict, env.EnvParams]:
    """Every strategy of ``options`` (:func:`strategies_of`) on the simulated farms: (name ->
    :class:`Result`), and the farms' plants. ``learnt``: the run's (seeds, S, A) tables, or a deep
    learner's :class:`aquajax.experiment.deeprun.Policies`; farm i uses seed i mod seeds. Every
    strategy is judged on the last season's weighings; the :data:`SEASONAL` strategies go through
    the ``seasons`` before it, each farm keeping its table. With ``options.truth`` the fish grow by
    that growth preset (the scenario's draws on top); the strategies still plan, estimate and
    recalibrate from the run's model."""
    check(options, setup)
    strategies = strategies_of(setup, options)
    if options.unvisited is not None:
        setup = setup._replace(unvisited=options.unvisited)
        config.check_warm_start(setup, "unvisited")  # a warm-started table deploys its argmax
    cfg, nominal = setup.static.env, setup.params.env
    key = jax.random.PRNGKey(options.seed)
    truth = None if options.truth is None else growth.preset(options.truth)
    plants = disturbance.draw(key, robustness.with_truth(nominal, truth), scenario, options.farms, cfg.system)
    wanted = {shielding.FALLBACK if "shield" in s else s for s in strategies}
    found = advice.solved(setup, nominal, tuple(n for n in suite.NAMES if n in wanted and n in SOLVED_FIRST))
    deep = setup.deep is not None
    rules = _rules(setup, found, options.band, learnt if deep else None)
    if deep:
        networks = jax.tree_util.tree_map(lambda x: jnp.asarray(np.asarray(x)[np.arange(options.farms) % setup.seeds]),
                                          learnt.params)
    else:
        tables = jnp.asarray(np.asarray(learnt)[np.arange(options.farms) % len(learnt)])
    alpha = float(setup.params.agent.alpha) if options.alpha is None else options.alpha
    out = {}
    for name in strategies:
        n = options.mpc_farms if name.startswith("mpc") else options.farms
        if n == 0:
            continue
        farms_n = jax.tree_util.tree_map(lambda x, n=n: x[:n], plants)
        if name in TABLES:
            q = tables[:n]
            actions = jax.vmap(lambda t: robustness.deployed_actions(t, setup))(q)
        else:
            q, actions = jnp.zeros((n, 1, 1), jnp.float32), jnp.zeros((n, 1), jnp.int32)
        policy = jax.tree_util.tree_map(lambda x, n=n: x[:n], networks) if name in NETWORKS else ()
        out[name] = _strategy(name, key, farms_n, q, actions, setup, rules, options, alpha, policy)
    return out, plants


def _strategy(name: str, key: Array, plants: env.EnvParams, q: Array, actions: Array, setup: config.Setup,
              rules: dict, options: Options, alpha: float, policy: Any) -> Result:
    """Strategy ``name`` on ``plants`` (N farms): its last season, after the seasons before it for
    the :data:`SEASONAL` strategies (a learning table goes on learning, a replanned one is re-solved
    between seasons)."""
    t0, n = time.perf_counter(), len(actions)
    by_season, planned, refused = [], None, 0
    for k in range(options.seasons - (options.seasons if name in SEASONAL else 1), options.seasons):
        # the weighings' keys: the last (judged) season's the same for every strategy and number of seasons
        keys = jax.random.split(jax.random.fold_in(key, options.seasons - k), options.farms)[:n]
        carry, days, firsts, models, rejected = _season(name, keys, plants, q, actions, setup, rules, options, alpha,
                                                        policy, planned)
        q, actions, refused = carry.q, carry.actions, refused + rejected
        if name in REPLANNED and k < options.seasons - 1:
            actions, planned, rejected = replanned(actions, firsts, days, plants, setup, options)
            refused += rejected
        by_season.append(_scores(days, plants, setup))
    outcome = robustness.Outcome(by_season[-1], time.perf_counter() - t0, n)
    return Result(outcome, days, firsts, models, [float(np.median(x["mape"])) for x in by_season], refused)


class Result(NamedTuple):
    """A strategy on the farms, in the last season."""

    outcome: robustness.Outcome  # metrics over the farms
    days: Day  # (N, horizon) NumPy leaves
    firsts: np.ndarray  # (N, 2), the stocking weighings: mean, sd, g
    models: env.EnvParams  # the farms' models at the season's end (refitted for REFITTED)
    median_mape_by_season: list[float]  # % (one entry unless the strategy learns)
    refits_refused: int  # REFITTED: refits the calibration refused (the farm kept its model)


def summarise(name: str, found: Result, plants: env.EnvParams, target: float, nominal: growth.GrowthParams) -> dict:
    """robustness.summarise's row of a strategy, with how often the shield acted, the estimate's
    error and (recalibrated MPC) the fitted coefficients' error at the season's end."""
    outcome, days, _, models, by_season, refused = found
    row = robustness.summarise(outcome, target)
    if len(by_season) > 1:
        row["median_mape_by_season"] = by_season
    n = outcome.cages
    true_w = np.concatenate([np.asarray(plants.w0[:n], float)[:, None], days.w[:, :-1]], axis=1)
    row["estimate_error_pct"] = float(np.median(np.mean(np.abs(days.w_hat / true_w - 1.0), axis=1)) * 100)
    if "shield" in name:
        row["shield"] = {"restricted": float(np.mean(days.shield == 1)), "fallback": float(np.mean(days.shield == 2))}
    if name in REFITTED:
        row["refits_refused"] = refused
    if name in RECALIBRATED:
        def error(values, k):  # median over the farms of |value / true - 1|, %
            return float(np.median(np.abs(np.asarray(values) / np.asarray(getattr(plants.growth, k)[:n]) - 1)) * 100)

        if type(plants.growth) is type(nominal):  # the fish's coefficients are the planner's kind
            refit = growth.model_of(nominal).CALIBRATED  # what was refitted (the default refit)
            row["coefficient_error_pct"] = {k: error(getattr(models.growth, k), k) for k in refit}
            row["nominal_coefficient_error_pct"] = {k: error(getattr(nominal, k), k) for k in refit}
    return row
