"""Today's ration from today's weighing, for every policy of a run: ``aquajax-advise RUN_DIR day=D weight=W``.

    aquajax-advise outputs/2026-12-17/10-00-00 day=120 weight=150 [records=FILE]
                   [growth.calibration=cal/calibration.json] [policy=q_seed0,mpc] [next=7]
                   [shield.band=0.05] [shield=false]

For each policy of the run (every seed's table as it deploys, and the baselines that act on
the day's weight: the DP and searched tables, the fine DP, MPC re-planned from the weighing, the
weighing-driven feeding chart ``feedback`` and the one-step inverses) it gives today's feeding
level, the ration in g per fish and kg per cage of ``system.stocking`` fish, the temperature
(tanks), and the weight the model predicts at the next weighing (``next`` days on, the policy
acting every day on the predicted weight; for a shielded table, the advised level held, as the
shield checks it). The model is the run's, or the calibrated one
(``growth.calibration``): MPC, the fine DP, the DP tables, the inverses and every prediction
use it; the trained tables stay as trained.

The shield (on by default, ``shield=false`` turns it off) keeps each table's advice inside a
safety band: the actions allowed are those whose level (and temperature), held until the next
weighing, brings the model's fish within ``shield.band`` (default 5 %) of the reference there.
The table's own choice stands if allowed ("shield": null); else the allowed action it values
most ("restricted"); if none is allowed, the fallback policy's (``shield.fallback``, default the
fine DP: "fallback").

With ``records=FILE`` (the CSV of :mod:`aquajax.records`), each table first keeps learning from
the farm's logged days (:mod:`aquajax.online`) and the updated tables are written to
``RUN_DIR/online/``; the advice is then that of the updated tables. Writes ``RUN_DIR/advice.json``
and prints a table.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from aquajax import calibrate, config, discretise, env, growth, online, policy, records, robustness, settings
from aquajax.baselines import control, dp, farm, feedback, inverse, suite

ADVISED = ("dp", "table_search", "dp_fine", "feedback", "inverse", "inverse_continuous", "mpc")


class Shield(NamedTuple):
    on: bool = True
    band: float = 0.05  # relative distance to the reference allowed at the next weighing
    fallback: str = "dp_fine"  # the model-based policy advised when no action stays in the band


def step_of(day: int, setup: config.Setup) -> int:
    """The decision step of culture day ``day`` (the last step starting on or before it)."""
    days = np.asarray(setup.reference.day)
    t = int(np.searchsorted(days, day, side="right")) - 1
    if t < 0 or t >= setup.static.env.horizon:
        raise ValueError(f"day={day} is outside the culture period's decisions: days {int(days[0])} to "
                         f"{int(days[setup.static.env.horizon - 1])} (the last day, {int(days[-1])}, has none)")
    return t


def _apply(state: env.EnvState, f, T, model: env.EnvParams, cfg: env.EnvConfig) -> env.EnvState:
    if cfg.system == "cage":  # the water, not the policy, sets a cage's temperature
        T = env.exogenous_temperature(state, model)
    return env.apply_controls(state, f, T, model, cfg)[1]


def predicted(state: env.EnvState, f, T, decide, model: env.EnvParams, cfg: env.EnvConfig, steps: int,
              n=None) -> jax.Array:
    """The model's weight ``steps`` steps on: (f, T) today, then ``decide`` every step; with ``n``
    (traced, 1 to ``steps``) only the first ``n`` steps are taken (the weight ``n`` steps on)."""
    first = _apply(state, f, T, model, cfg)

    def day(s, i):
        f_s, T_s = decide(s)
        moved = _apply(s, f_s, T_s, model, cfg)
        return moved if n is None else jax.tree_util.tree_map(lambda a, b: jnp.where(i < n, a, b), moved, s), None

    return jax.lax.scan(day, first, jnp.arange(1, steps))[0].w


def _table_rule(actions: jax.Array, model: env.EnvParams, cfg: env.EnvConfig, grid: discretise.Discretiser):
    def decide(state):
        return env.controls(actions[discretise.state_index(state.w, state.t, grid)], state, model, cfg)
    return decide


def rules(setup: config.Setup, q_tables: np.ndarray, model: env.EnvParams, names: tuple[str, ...],
          today: env.EnvState) -> dict:
    """Name -> decide(state) -> (f, T) of every policy: each table as deployed (``q_seed<i>``) and
    the baselines of ``names`` (of :data:`ADVISED`), solved on ``model``; ``today`` is the weighing."""
    cfg, grid, options = setup.static.env, setup.static.grid, setup.baselines
    out = {f"q_seed{i}": _table_rule(robustness.deployed_actions(q, setup), model, cfg, grid)
           for i, q in enumerate(np.asarray(q_tables))}
    found = solved(setup, model, names)
    T_farm = farm.tank_temperature(model, options.tank_temperature)
    for name in names:
        if name in ("dp", "table_search"):
            out[name] = _table_rule(jnp.argmax(jnp.asarray(found[name].extra["q"][0]), -1), model, cfg, grid)
        elif name == "dp_fine":
            out[name] = fine_rule(found[name], model, cfg)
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


def fine_rule(result: suite.Result, model, cfg):
    """decide(state) -> (f, T) of the fine DP solved in ``result``."""
    solution = dp.FineSolution(w_grid=jnp.asarray(result.extra["w_grid"]), value=jnp.asarray(result.extra["value"][0]))
    return lambda state: env.controls(dp.fine_action(solution, state, model, cfg), state, model, cfg)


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


def advise(setup: config.Setup, q_tables: np.ndarray, model: env.EnvParams, day: int, weight: float,
           next_days: int = 7, names: tuple[str, ...] | None = None, shield: Shield | None = None) -> dict:
    """The advice of every policy (``names``: a subset, default all) for fish of ``weight`` g on
    ``day`` (``shield`` default: :class:`Shield`())."""
    shield = Shield() if shield is None else shield
    if not (np.isfinite(weight) and weight > 0):
        raise ValueError(f"weight={weight} must be a positive number of grams")
    if next_days < 1:
        raise ValueError(f"next={next_days} must be >= 1 day")
    t = step_of(day, setup)
    cfg, grid = setup.static.env, setup.static.grid
    steps = max(1, min(round(next_days / float(setup.params.env.step_days)), cfg.horizon - t))
    available = [f"q_seed{i}" for i in range(len(q_tables))] + [n for n in ADVISED if n in setup.baselines.names]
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
                then = _held(f, T)  # what the shield checks: the advised level until the next weighing
            note = "the fallback's action" if acted == "fallback" else _table_note(q_tables[i], setup, s, action,
                                                                                    weight)
        w_next = float(jax.jit(predicted, static_argnums=(3, 5, 6))(state, f, T, then, model, cfg, steps))
        grams = float(growth.daily_ration(weight, f, model.growth))
        out[name] = {"feeding_level": float(f), "temperature_C": float(T), "ration_g_per_fish": grams,
                     "ration_kg_per_cage": grams * setup.stocking / 1000.0, "percent_body_weight": 100 * grams / weight,
                     "predicted_weight_g": w_next, "shield": acted, "note": note}
    return {"day": int(day), "weight_g": float(weight), "step": t, "next_weighing_day": int(
        np.asarray(setup.reference.day)[t + steps]), "reference_at_next_weighing_g": target,
        "stocking": setup.stocking, "shield_band": shield.band if shield.on else None, "policies": out}


def _shielded(setup, q, state, action, fallback, model, steps, target, band):
    """(f, T, what the shield did: None, "restricted" or "fallback", the table's action advised or
    None) for a table's ``action`` (:func:`shielded_controls`)."""
    row = jnp.asarray(q)[discretise.state_index(state.w, state.t, setup.static.grid)]
    shield = jax.jit(shielded_controls, static_argnums=(3, 5, 6))
    f, T, kind, advised = shield(row, jnp.int32(action), state, fallback, model, setup.static.env, steps,
                                 jnp.int32(steps), target, band)
    return f, T, SHIELD_ACTS[int(kind)], None if int(advised) < 0 else int(advised)


SHIELD_ACTS = (None, "restricted", "fallback")  # what :func:`shielded_controls`'s kind 0, 1, 2 means


def shielded_controls(q_row: jax.Array, action: jax.Array, state: env.EnvState, fallback, model: env.EnvParams,
                      cfg: env.EnvConfig, steps: int, n: jax.Array, target: jax.Array, band: float):
    """The shielded controls (pure; jittable): (f, T, kind, the action advised or -1).

    The actions allowed are those whose level (and temperature), held for ``n`` steps (at most
    the static ``steps``), bring the model's fish within ``band`` of ``target`` g. The table's
    ``action`` stands if allowed (kind 0); else the allowed action of the largest ``q_row`` (A,)
    value (1); if none is allowed, ``fallback(state) -> (f, T)`` (2, action -1)."""
    def outcome(a):
        f, T = env.controls(a, state, model, cfg)
        return predicted(state, f, T, _held(f, T), model, cfg, steps, n)

    w_next = jax.vmap(outcome)(jnp.arange(cfg.n_actions, dtype=jnp.int32))
    inside = jnp.abs(w_next - target) <= band * target
    chosen = jnp.where(inside[action], action, jnp.argmax(jnp.where(inside, q_row, -jnp.inf))).astype(jnp.int32)
    f, T = env.controls(chosen, state, model, cfg)
    f_back, T_back = fallback(state)
    some = inside.any()
    kind = jnp.where(inside[action], 0, jnp.where(some, 1, 2))
    return jnp.where(some, f, f_back), jnp.where(some, T, T_back), kind, jnp.where(some, chosen, -1)


def _held(f, T):
    """A rule that keeps the level ``f`` and temperature ``T``: a held action."""
    return lambda _: (f, T)


def table(advice: dict) -> str:
    """One screen: per policy the level, ration, temperature and predicted weight."""
    lines = [f"[aquajax] advice for day {advice['day']}, fish of {advice['weight_g']:g} g "
             f"({advice['stocking']} per cage); next weighing day {advice['next_weighing_day']}, "
             f"reference {advice['reference_at_next_weighing_g']:.1f} g",
             f"  {'policy':<20}{'level':>7}{'% bw':>7}{'g/fish':>9}{'kg/cage':>9}{'T C':>7}{'predicted g':>13}  note"]
    for name, a in advice["policies"].items():
        note = "; ".join(x for x in (f"shield: {a['shield']}" if a["shield"] else "", a["note"]) if x)
        lines.append(f"  {name:<20}{a['feeding_level']:>7.3f}{a['percent_body_weight']:>7.2f}"
                     f"{a['ration_g_per_fish']:>9.3f}{a['ration_kg_per_cage']:>9.3f}{a['temperature_C']:>7.2f}"
                     f"{a['predicted_weight_g']:>13.2f}  {note}")
    return "\n".join(lines)


def parse(argv: list[str] | None) -> tuple[Path, dict]:
    parser = argparse.ArgumentParser(
        prog="aquajax-advise", description="Today's ration from today's weighing, for every policy of a run.",
        epilog="example: aquajax-advise outputs/2026-12-17/10-00-00 day=120 weight=150 "
               "records=farm.csv growth.calibration=cal/calibration.json")
    parser.add_argument("run_dir", type=Path, help="a finished aquajax-train run directory (or a point_NNN/)")
    parser.add_argument("settings", nargs="*", help="day=D weight=W [records=FILE] [growth.calibration=FILE] "
                        "[policy=A,B] [next=DAYS] [shield=true|false] [shield.band=X] [shield.fallback=NAME] "
                        "[online.alpha=X]")
    args = parser.parse_args(argv)
    opts = settings.key_values(args.settings, ("day", "weight", "records", "growth.calibration", "policy", "next",
                                               "shield", "shield.band", "shield.fallback", "online.alpha"))
    for needed in ("day", "weight"):
        if needed not in opts:
            raise ValueError(f"{needed}= is required (e.g. day=120 weight=150)")
    return args.run_dir, opts


def run(run_dir: Path, opts: dict) -> dict:
    """Load the run, learn from the records if given, advise; write ``advice.json``; the advice."""
    day, weight = settings.number(opts, "day", int), settings.number(opts, "weight", float)
    default = Shield()
    shield = Shield(on=settings.flag(opts, "shield", True),
                    band=settings.number(opts, "shield.band", float, default.band),
                    fallback=opts.get("shield.fallback", default.fallback))
    if not 0 < shield.band < 1:
        raise ValueError(f"shield.band={shield.band} must be in (0, 1)")
    setup, q = robustness.load_tables(run_dir, "aquajax-advise")
    model = setup.params.env
    if "growth.calibration" in opts:
        preset, fitted = calibrate.coefficients_of(opts["growth.calibration"])
        trained_on = robustness.run_config(Path(run_dir))["growth"]["preset"]
        if preset != trained_on:
            raise ValueError(f"growth.calibration={opts['growth.calibration']!r} was fitted from growth preset "
                             f"{preset!r}, the run's is {trained_on!r}")
        model = model._replace(growth=model.growth._replace(**{k: jnp.float32(v) for k, v in fitted.items()}))
        growth.validate(growth.GrowthParams(*(float(x) for x in model.growth)))
    next_days = settings.number(opts, "next", int, 7)
    learnt = None
    if "records" in opts:
        rec = records.load(opts["records"])
        next_days = settings.number(opts, "next", int, online.weighing_interval(rec))
        q, learnt = online.learn(setup, q, rec, model, settings.number(opts, "online.alpha", float, None))
        online.write(Path(run_dir) / "online", q, learnt)
    names = tuple(opts["policy"].split(",")) if "policy" in opts else None
    advice = advise(setup, q, model, day, weight, next_days, names, shield)
    advice.update(records=opts.get("records"), calibration=opts.get("growth.calibration"), online=learnt)
    (Path(run_dir) / "advice.json").write_text(json.dumps(advice, indent=2) + "\n")
    return advice


def main(argv: list[str] | None = None) -> None:
    try:
        run_dir, opts = parse(argv)
        advice = run(run_dir, opts)
    except ValueError as err:
        print(f"aquajax-advise: error: {err}", file=sys.stderr)
        sys.exit(2)
    print(table(advice))
    if advice["online"]:
        print(f"[aquajax] tables updated from {advice['online']['transitions']} logged days; "
              f"written to {Path(run_dir) / 'online'}")
    print(f"[aquajax] written to {Path(run_dir) / 'advice.json'}")


if __name__ == "__main__":
    main()
