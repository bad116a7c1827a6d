"""Every baseline of a run, batched over its grid points: what a learned policy is judged by.

    results = suite.run(options, env_params, gamma, config, grid, episode_end, max_steps)

``env_params`` leaves carry a leading point axis P (one entry per grid point:
its reward, lambda and growth coefficients); each baseline is one ``vmap``
over it and one compilation. Every result holds the rollout, its metrics
(:data:`aquajax.evaluation.metrics.METRICS`), the objective (the undiscounted sum of the
training reward along the rollout) and the wall time, compilation included.
"""

from __future__ import annotations

import time
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from aquajax.baselines import control, dp, farm, feedback, inverse
from aquajax.evaluation import evaluate, metrics
from aquajax.ranges import Rule, above, at_least
from aquajax.sim import env
from aquajax.tabular.discretise import Discretiser

NAMES = ("oracle", "mpc", "dp", "table_search", "dp_fine", "farm_table", "constant", "feedback", "inverse",
         "inverse_continuous")
LABELS = {"oracle": "oracle (open loop)", "mpc": "MPC", "dp": "DP (table)", "table_search": "table search",
          "dp_fine": "DP (fine grid)",
          "farm_table": "farm table", "constant": "constant ration", "feedback": "chart + weighings",
          "inverse": "one-step inverse", "inverse_continuous": "one-step inverse (cont.)"}


WARM_STARTS = ("none", "dp", "fine_dp")  # agent.q_init_from: the tables a learner may start from (warm_tables)


class Options(NamedTuple):
    """Which baselines run and their settings (static, hashable; config ``baseline_options``)."""

    names: tuple[str, ...] = NAMES
    solver: control.SolverOptions = control.SolverOptions(500, 1e-5, 5)  # oracle
    mpc_window: int = 56  # days planned ahead each day
    mpc_solver: control.SolverOptions = control.SolverOptions(50, 1e-4, 1)  # each day's solve
    dp_weights_per_bin: int = 16  # representative weights per weight bin
    dp_tol: float = 1e-6  # fixed-point tolerance of each time bin's values
    search_sweeps: int = 2  # table search: passes over the days of the greedy rollout
    fine_dw: float = 0.25  # fine weight grid spacing, g
    fine_range: tuple[float, float] = (0.5, 1.5)  # fine grid from/to these multiples of min/max w_ref
    farm_upper_g: tuple[float, ...] = farm.CHART_UPPER_G
    farm_percent: tuple[float, ...] = farm.CHART_PERCENT
    tank_temperature: float | None = None  # farm, feedback and inverse_continuous tanks' degC; None = Topt in range
    weigh_every: int = 7  # feedback: steps between weighings (step 0 is one)
    feedback_scale_range: tuple[float, float] = (0.02, 1.0)  # feedback: the chart scales c searched, low to high
    feedback_scale_points: int = 48  # feedback: values of c, evenly spaced in log
    feedback_gains: tuple[float, ...] = (0.0, 1.0, 2.0, 4.0, 8.0, 16.0, 32.0, 64.0)  # feedback: gains k searched
    feedback_factor_max: float = 2.0  # feedback: the correction factor's upper bound


class Result(NamedTuple):
    rollout: evaluate.Rollout  # leaves (P, ...)
    metrics: dict  # name -> (P,)
    objective: np.ndarray  # (P,), undiscounted sum of rewards
    seconds: float  # wall time of all points, compilation included
    extra: dict  # baseline-specific (P, ...) arrays: "q" (dp), "f" (constant), "scale" and "gain" (feedback), ...


# baseline_options.<key>: the values each setting may take, written once (the schema's
# aquajax.config.schema.BaselineOptions and check_options read them)
OPTION_RULES = {
    "max_iter": at_least(1), "tol": above(0), "restarts": at_least(1), "mpc_window": at_least(1, " days"),
    "mpc_max_iter": at_least(1), "mpc_tol": above(0), "dp_weights_per_bin": at_least(1), "dp_tol": above(0),
    "search_sweeps": at_least(1), "fine_dw": above(0, " g"),
    "fine_range": Rule(lambda x: len(x) == 2 and 0 < x[0] < 1 < x[1], "a pair [low, high] with 0 < low < 1 < high"),
    "weigh_every": at_least(1, " steps between weighings (days at step_days 1)"),
    "feedback_scale_range": Rule(lambda x: len(x) == 2 and 0 < x[0] < x[1], "a pair [low, high] with 0 < low < high"),
    "feedback_scale_points": at_least(1),
    "feedback_gains": Rule(lambda x: len(x) >= 1 and all(np.isfinite(v) and v >= 0 for v in x),
                           "a non-empty list of numbers >= 0"),
    "feedback_factor_max": at_least(1),
}
WHOLE = ("max_iter", "restarts", "mpc_window", "mpc_max_iter", "dp_weights_per_bin", "search_sweeps", "weigh_every",
         "feedback_scale_points")  # the settings that count something


def option_values(options: Options) -> dict:
    """``options`` by their ``baseline_options`` key (those of :data:`OPTION_RULES`)."""
    solver, mpc = options.solver, options.mpc_solver
    values = {"max_iter": solver.max_iter, "tol": solver.tol, "restarts": solver.restarts,
              "mpc_max_iter": mpc.max_iter, "mpc_tol": mpc.tol}
    return {key: values[key] if key in values else getattr(options, key) for key in OPTION_RULES}


def check_options(options: Options) -> None:
    """Raise ValueError (one line) on unusable baseline settings, before compiling."""
    unknown = [n for n in options.names if n not in NAMES]
    if unknown:
        raise ValueError(f"unknown baseline(s) {unknown}; allowed: {list(NAMES)}")
    if len(set(options.names)) != len(options.names):
        raise ValueError(f"baselines={list(options.names)} lists a baseline twice")
    for key, value in option_values(options).items():
        whole = key in WHOLE
        shown = list(value) if isinstance(value, tuple) else value
        if whole and not (isinstance(value, int) and not isinstance(value, bool)):
            raise ValueError(f"baseline_options.{key}={shown!r} must be a whole number")
        numbers = np.atleast_1d(np.asarray(value, float))
        if not (np.all(np.isfinite(numbers)) and OPTION_RULES[key].ok(value)):
            raise ValueError(f"baseline_options.{key}={shown!r} is out of range; allowed: "
                             f"{'a whole number ' if whole else ''}{OPTION_RULES[key].allowed}")
    farm.check_table(options.farm_upper_g, options.farm_percent)


def _timed(fn, *args):
    t0 = time.perf_counter()
    out = jax.block_until_ready(fn(*args))
    return jax.tree_util.tree_map(np.asarray, out), time.perf_counter() - t0


def _result(rollout, seconds, **extra) -> Result:
    m = metrics.summary(rollout.w, rollout.w_ref, rollout.ration)
    return Result(rollout=rollout, metrics={k: np.asarray(v) for k, v in m.items()},
                  objective=np.asarray(rollout.reward).sum(axis=-1), seconds=seconds, extra=extra)


class Problem(NamedTuple):
    """What every baseline is computed for: the points' environments and the learner's MDP."""

    env_params: env.EnvParams  # leaves (P, ...), one entry per grid point
    gamma: jax.Array  # (P,), the learner's discount (table DP)
    temperature: jax.Array  # (P,), degC: tanks' under the farm, feedback and inverse_continuous baselines
    config: env.EnvConfig
    grid: Discretiser
    episode_end: str
    max_steps: int | None


def _per_point(fn, *args):
    """``fn`` vmapped over the points and jitted; its output on ``args`` (numpy) and the seconds it took."""
    return _timed(jax.jit(jax.vmap(fn)), *args)


def _point_by_point(fn, *args):
    """As :func:`_per_point`, the points solved one after the other (``lax.map``), for the L-BFGS
    solvers: batched, their nested while loops run every point until the slowest is done, and ran
    6x slower than one point at a time (oracle, 3 tank problems: 17 ms against 2.9 ms an iteration)."""
    return _timed(jax.jit(lambda *a: jax.lax.map(lambda x: fn(*x), a)), *args)


def _oracle(o: Options, pb: Problem) -> Result:
    plan, s = _point_by_point(lambda p: control.oracle(p, pb.config, o.solver), pb.env_params)
    return _result(plan.rollout, s, iterations=plan.iterations)


def _mpc(o: Options, pb: Problem) -> Result:
    plan, s = _point_by_point(lambda p: control.mpc(p, pb.config, o.mpc_window, o.mpc_solver), pb.env_params)
    return _result(plan.rollout, s, iterations=plan.iterations)


def _dp(o: Options, pb: Problem) -> Result:
    def table_dp(p, gamma):
        model = dp.table_model(p, pb.config, pb.grid, o.dp_weights_per_bin, pb.episode_end, pb.max_steps)
        solution = dp.solve_table(model, gamma, o.dp_tol)
        return evaluate.greedy_rollout(solution.q, p, pb.config, pb.grid), solution

    (rollout, solution), s = _per_point(table_dp, pb.env_params, pb.gamma)
    return _result(rollout, s, q=solution.q, iterations=solution.iterations)


def _table_search(o: Options, pb: Problem, solved: Result | None = None) -> Result:
    """Table search from the table DP's greedy table (``solved``: the DP's result, computed
    here if not given); its seconds include the DP's."""
    solved = _dp(o, pb) if solved is None else solved

    def search(p, q_dp):
        policy = dp.search_table(jnp.argmax(q_dp, axis=-1), p, pb.config, pb.grid, o.search_sweeps)
        return evaluate.policy_rollout(policy, p, pb.config, pb.grid), jax.nn.one_hot(policy, pb.config.n_actions)

    (rollout, q), s = _per_point(search, pb.env_params, solved.extra["q"])
    return _result(rollout, s + solved.seconds, q=q)


def _dp_fine(o: Options, pb: Problem) -> Result:
    w_grid = dp.fine_grid(pb.env_params.w_ref, o.fine_dw, *o.fine_range)
    def fine(p):
        solution = dp.solve_fine(p, pb.config, w_grid)
        return dp.fine_rollout(solution, p, pb.config), solution.value

    (rollout, value), s = _per_point(fine, pb.env_params)
    return _result(rollout, s, value=value, w_grid=np.asarray(w_grid))


def fine_solution(result: Result, point: int = 0) -> dp.FineSolution:
    """The fine DP's solution of one point of its :class:`Result` (``dp_fine``)."""
    return dp.FineSolution(w_grid=jnp.asarray(result.extra["w_grid"]), value=jnp.asarray(result.extra["value"][point]))


def _farm_table(o: Options, pb: Problem) -> Result:
    upper, percent = (jnp.asarray(x) for x in farm.check_table(o.farm_upper_g, o.farm_percent))
    rollout, s = _per_point(lambda p, T: farm.table_rollout(p, pb.config, upper, percent, T),
                            pb.env_params, pb.temperature)
    return _result(rollout, s)


def _constant(o: Options, pb: Problem) -> Result:
    def constant(p, T):
        f = farm.constant_level(p, pb.config, T)
        return farm.constant_rollout(p, pb.config, f, T), f

    (rollout, f), s = _per_point(constant, pb.env_params, pb.temperature)
    return _result(rollout, s, f=f)


def _feedback(o: Options, pb: Problem) -> Result:
    chart = feedback.Chart(*(jnp.asarray(x) for x in farm.check_table(o.farm_upper_g, o.farm_percent)))
    rule = feedback.Rule(o.weigh_every, o.feedback_factor_max)
    grid = feedback.candidates(o.feedback_scale_range, o.feedback_scale_points, o.feedback_gains)

    def tuned(p, T):
        gains = feedback.tune(p, pb.config, chart, rule, T, grid)
        return feedback.rollout(p, pb.config, chart, gains, rule, T), gains

    (rollout, gains), s = _per_point(tuned, pb.env_params, pb.temperature)
    return _result(rollout, s, scale=gains.scale, gain=gains.gain)


def _inverse(o: Options, pb: Problem) -> Result:
    rollout, s = _per_point(lambda p: inverse.rollout(p, pb.config), pb.env_params)
    return _result(rollout, s)


def _inverse_continuous(o: Options, pb: Problem) -> Result:
    rollout, s = _per_point(lambda p, T: inverse.continuous_rollout(p, pb.config, T), pb.env_params,
                            pb.temperature)
    return _result(rollout, s)


_RUNNERS = {"oracle": _oracle, "mpc": _mpc, "dp": _dp, "table_search": _table_search, "dp_fine": _dp_fine,
            "farm_table": _farm_table, "constant": _constant, "feedback": _feedback, "inverse": _inverse,
            "inverse_continuous": _inverse_continuous}


def warm_tables(kind: str, options: Options, env_params: env.EnvParams, gamma: jax.Array, config: env.EnvConfig,
                grid: Discretiser, episode_end: str = "fixed", max_steps: int | None = None) -> np.ndarray:
    """A learner's initial tables (P, S, A) from a model-based solution of each point
    (``agent.q_init_from``): ``dp``, the table DP's action values (discounted by ``gamma``, as the
    learner's); ``fine_dp``, the fine DP's undiscounted values projected on the table
    (:func:`aquajax.baselines.dp.fine_table`). Settings as the baselines' (``options``)."""
    if kind == "dp":
        problem = Problem(env_params, gamma, jnp.zeros_like(gamma), config, grid, episode_end, max_steps)
        return _dp(options, problem).extra["q"]
    w_grid = dp.fine_grid(env_params.w_ref, options.fine_dw, *options.fine_range)
    q, _ = _per_point(lambda p: dp.fine_table(dp.solve_fine(p, config, w_grid), p, config, grid), env_params)
    return q


def run(
    options: Options,
    env_params: env.EnvParams,
    gamma: jax.Array,
    config: env.EnvConfig,
    grid: Discretiser,
    episode_end: str = "fixed",
    max_steps: int | None = None,
) -> dict[str, Result]:
    """Every baseline of ``options.names`` for each point (leading axis of ``env_params`` and ``gamma``)."""
    check_options(options)
    temperature = jax.vmap(lambda p: farm.tank_temperature(p, options.tank_temperature))(env_params)
    problem = Problem(env_params, gamma, temperature, config, grid, episode_end, max_steps)
    results: dict[str, Result] = {}
    for name in sorted(options.names, key=NAMES.index):  # the table DP before the table search built on it
        if name == "table_search":
            results[name] = _table_search(options, problem, results.get("dp"))
        else:
            results[name] = _RUNNERS[name](options, problem)
    return {name: results[name] for name in options.names}
