"""Today's ration from today's weighing: every policy's advice on a model, and the shield.

A policy here is a rule ``state -> (f, T)`` on the run's (or a calibrated) model: each seed's
deployed table (a deep learner's run: each seed's network), and the baselines that act on the day's
weight (the DP and searched tables, the fine DP, MPC re-planned from the weighing, the weighing-
driven chart ``feedback``, the one-step inverses). The shield
(:mod:`aquajax.evaluation.shielding`) keeps a table's advice inside a safety band: the actions whose
level (and temperature), held until the next weighing, bring the model's fish within ``band`` of
the reference there; the table's own choice if allowed, else the allowed action it values most
("restricted"), else the fallback policy's ("fallback").
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from aquajax import config
from aquajax.baselines import control, dp, farm, feedback, inverse, suite
from aquajax.evaluation import shielding
from aquajax.experiment import robustness
from aquajax.sim import env, growth
from aquajax.tabular import discretise, policy

ADVISED = ("dp", "table_search", "dp_fine", "feedback", "inverse", "inverse_continuous", "mpc")


class Shield(NamedTuple):
    on: bool = True
    band: float = shielding.BAND  # relative distance to the reference allowed at the next weighing
    fallback: str = shielding.FALLBACK  # the model-based policy advised when no action stays in the band


def step_of(day: int, setup: config.Setup) -> int:
    """The decision step of culture day ``day`` (the last step starting on or before it)."""
    days = np.asarray(setup.reference.day)
    t = int(np.searchsorted(days, day, side="right")) - 1
    if t < 0 or t >= setup.static.env.horizon:
        raise ValueError(f"day={day} is outside the culture period's decisions: days {int(days[0])} to "
                         f"{int(days[setup.static.env.horizon - 1])} (the last day, {int(days[-1])}, has none)")
    return t


def _table_rule(actions: jax.Array, model: env.EnvParams, cfg: env.EnvConfig, grid: discretise.Discretiser):
    def decide(state):
        return env.controls(actions[discretise.state_index(state.w, state.t, grid)], state, model, cfg)
    return decide


def learnt_names(setup: config.Setup, learnt) -> list[str]:
    """The names of a run's learnt policies: ``q_seed<i>`` (tables), ``<learner>_seed<i>`` (networks)."""
    if setup.deep is not None:
        return [f"{setup.learner}_seed{i}" for i in range(setup.seeds)]
    return [f"q_seed{i}" for i in range(len(learnt))]


def _deep_rules(setup: config.Setup, found, model: env.EnvParams) -> dict:
    """``<learner>_seed<i>`` -> decide(state) -> (f, T): each seed's deterministic network
    (:class:`aquajax.experiment.deeprun.Policies`) observing ``state`` in ``model``."""
    from aquajax.learners.deep import deeprl

    def rule(i):
        return deeprl.controls_rule(found.algo, jax.tree_util.tree_map(lambda x: x[i], found.params), found.fish,
                                    model)

    return {f"{setup.learner}_seed{i}": rule(i) for i in range(setup.seeds)}


def rules(setup: config.Setup, learnt, model: env.EnvParams, names: tuple[str, ...],
          today: env.EnvState) -> dict:
    """Name -> decide(state) -> (f, T) of every policy: each table as deployed (``q_seed<i>``; a deep
    learner's run: each seed's network, ``<learner>_seed<i>``) and the baselines of ``names`` (of
    :data:`ADVISED`), solved on ``model``; ``today`` is the weighing."""
    cfg, grid, options = setup.static.env, setup.static.grid, setup.baselines
    if setup.deep is not None:
        out = _deep_rules(setup, learnt, model)
    else:
        out = {f"q_seed{i}": _table_rule(robustness.deployed_actions(q, setup), model, cfg, grid)
               for i, q in enumerate(np.asarray(learnt))}
    found = solved(setup, model, names)
    T_farm = farm.tank_temperature(model, options.tank_temperature)
    for name in names:
        if name in ("dp", "table_search"):
            out[name] = _table_rule(jnp.argmax(jnp.asarray(found[name].extra["q"][0]), -1), model, cfg, grid)
        elif name == "dp_fine":
            out[name] = dp.fine_rule(suite.fine_solution(found[name]), model, cfg)
        elif name == "feedback":
            out[name] = _feedback_rule(found[name], model, options, T_farm, today)
        elif name == "inverse":
            out[name] = lambda s: env.controls(inverse.grid_action(s, model, cfg), s, model, cfg)
        elif name == "inverse_continuous":
            out[name] = lambda s: (inverse.continuous_level(s, T_farm, model, cfg), T_farm)
        elif name == "mpc":
            out[name] = mpc_rule(model, cfg, options)
    return out


def solved(setup: config.Setup, model: env.EnvParams, names: tuple[str, ...]) -> dict:
    """Name -> :class:`suite.Result` of the baselines of ``names`` that solve something on ``model``
    before acting (all but MPC and the inverses, which solve as they act)."""
    wanted = tuple(n for n in names if n not in ("mpc", "inverse", "inverse_continuous"))
    if not wanted:
        return {}
    one_point = jax.tree_util.tree_map(lambda x: jnp.asarray(x)[None], model)
    return suite.run(setup.baselines._replace(names=wanted), one_point, jnp.asarray(setup.params.agent.gamma)[None],
                     setup.static.env, setup.static.grid, setup.static.episode_end, setup.static.max_steps)


def _feedback_rule(result: suite.Result, model, options: suite.Options, T_farm, today: env.EnvState):
    """The weighing-driven chart, ``today`` being a weighing (and the last one while predicting)."""
    gains = feedback.Gains(*(jnp.asarray(result.extra[k][0]) for k in ("scale", "gain")))
    chart = feedback.Chart(*(jnp.asarray(x) for x in farm.check_table(options.farm_upper_g, options.farm_percent)))
    weighed = feedback.Weighing(w=today.w, t=today.t)

    def decide(state):
        grams = feedback.ration(weighed, state.t, chart, model.w_ref, gains, options.feedback_factor_max)
        return farm.ration_level(grams, state.w, model), T_farm
    return decide


def mpc_rule(model, cfg, options: suite.Options):
    """decide(state) -> (f, T): MPC re-planned from ``state`` on ``model``."""
    z0 = jnp.zeros((options.mpc_window, 2), jnp.float32)

    def decide(state):
        z, _ = control.minimise(lambda z: -control.plan_return(z, state, model, cfg), z0, options.mpc_solver)
        return control.controls_from_logits(z[0], state, model, cfg)
    return decide


def _table_note(q: np.ndarray, setup: config.Setup, state_index: int, action: int, weight: float) -> str:
    grid = setup.static.grid
    top = grid.w_min + (grid.n_wbins - 1) * grid.dw
    notes = []
    if weight < grid.w_min or weight >= top:
        notes.append(f"weight beyond the table's grid ({grid.w_min:g}-{top:g} g): its nearest bin's action")
    tried = np.asarray(policy.tried(jnp.asarray(q), robustness.initial_table(setup)))[state_index]
    if not tried.any():
        notes.append("a state training never visited")
    elif not tried[action]:
        notes.append("an action training never tried in this state")
    return "; ".join(notes)


def advise(setup: config.Setup, q_tables, model: env.EnvParams, day: int, weight: float,
           next_days: int = 7, names: tuple[str, ...] | None = None, shield: Shield | None = None) -> dict:
    """The advice of every policy (``names``: a subset, default all) for fish of ``weight`` g on
    ``day`` (``shield`` default: :class:`Shield`()). ``q_tables``: the run's tables (seeds, S, A),
    or a deep learner's :class:`aquajax.experiment.deeprun.Policies` (each seed's network advises;
    the shield keeps its level if held until the next weighing it stays in the band, else the
    fallback's)."""
    shield = Shield() if shield is None else shield
    if not (np.isfinite(weight) and weight > 0):
        raise ValueError(f"weight={weight} must be a positive number of grams")
    if next_days < 1:
        raise ValueError(f"next={next_days} must be >= 1 day")
    t = step_of(day, setup)
    cfg, grid = setup.static.env, setup.static.grid
    steps = max(1, min(round(next_days / float(setup.params.env.step_days)), cfg.horizon - t))
    available = learnt_names(setup, q_tables) + [n for n in ADVISED if n in setup.baselines.names]
    chosen = tuple(available if names is None else names)
    unknown = [n for n in chosen if n not in available]
    if unknown:
        raise ValueError(f"policy={','.join(unknown)} is not among this run's: {','.join(available)}")
    if shield.on and shield.fallback not in ADVISED:
        raise ValueError(f"shield.fallback={shield.fallback!r} is unknown; allowed: {','.join(ADVISED)}")
    wanted = tuple(n for n in ADVISED if n in chosen or (shield.on and n == shield.fallback))
    state = env.EnvState(w=jnp.float32(weight), t=jnp.int32(t), feed=jnp.float32(0.0))
    deciders = rules(setup, q_tables, model, wanted, state)
    target = float(np.asarray(model.w_ref)[t + steps])
    keep = jax.jit(shielding.held_or_fallback, static_argnums=(3, 5, 6, 9))  # a network's level in the band
    out = {}
    for name in chosen:
        decide = deciders[name]
        f, T = decide(state)
        note, acted, then = "", None, decide
        if name.startswith("q_seed"):
            i = int(name[6:])
            s = int(discretise.state_index(state.w, state.t, grid))
            action = int(robustness.deployed_actions(q_tables[i], setup)[s])
            if shield.on:
                f, T, acted, action = _shielded(setup, q_tables[i], state, action, deciders[shield.fallback], model,
                                                steps, target, shield.band)
                then = shielding.held(f, T)  # what the shield checks: the advised level until the next weighing
            note = "the fallback's action" if acted == "fallback" else _table_note(q_tables[i], setup, s, action,
                                                                                    weight)
        elif setup.deep is not None and name.startswith(f"{setup.learner}_seed") and shield.on:
            f, T, kind = keep(f, T, state, deciders[shield.fallback], model, cfg, steps, jnp.int32(steps),
                              jnp.float32(target), shield.band)
            if int(kind) == 2:  # the network's level leaves the band: the fallback's
                acted, then, note = "fallback", deciders[shield.fallback], "the fallback's action"
            else:
                then = shielding.held(f, T)
        w_next = float(jax.jit(shielding.predicted, static_argnums=(3, 5, 6))(state, f, T, then, model, cfg, steps))
        grams = float(growth.daily_ration(weight, f, model.growth))
        out[name] = {"feeding_level": float(f), "temperature_C": float(T), "ration_g_per_fish": grams,
                     "ration_kg_per_cage": grams * setup.stocking / 1000.0, "percent_body_weight": 100 * grams / weight,
                     "predicted_weight_g": w_next, "shield": acted, "note": note}
    return {"day": int(day), "weight_g": float(weight), "step": t, "next_weighing_day": int(
        np.asarray(setup.reference.day)[t + steps]), "reference_at_next_weighing_g": target,
        "stocking": setup.stocking, "system": cfg.system, "shield_band": shield.band if shield.on else None,
        "recommended": recommended(out, target), "policies": out}


def recommended(policies: dict, target: float) -> str:
    """The policy to follow today: the one whose predicted weight at the next weighing lies nearest
    the reference there (on the model the advice uses), the smaller ration on a tie."""
    return min(policies, key=lambda n: (round(abs(policies[n]["predicted_weight_g"] - target), 6),
                                        policies[n]["ration_g_per_fish"]))


def _shielded(setup, q, state, action, fallback, model, steps, target, band):
    """(f, T, what the shield did: None, "restricted" or "fallback", the table's action advised or
    None) for a table's ``action`` (:func:`aquajax.evaluation.shielding.controls`)."""
    row = jnp.asarray(q)[discretise.state_index(state.w, state.t, setup.static.grid)]
    shield = jax.jit(shielding.controls, static_argnums=(3, 5, 6))
    f, T, kind, advised = shield(row, jnp.int32(action), state, fallback, model, setup.static.env, steps,
                                 jnp.int32(steps), target, band)
    return f, T, shielding.KINDS[int(kind)], None if int(advised) < 0 else int(advised)
