"""Every baseline of a run, batched over its grid points: what a learned policy is judged by.

    results = suite.run(options, env_params, gamma, config, grid, episode_end, max_steps)

``env_params`` leaves carry a leading point axis P (one entry per grid point:
its reward, lambda and growth coefficients); each baseline is one ``vmap``
over it and one compilation. Every result holds the rollout, its metrics
(:data:`aquajax.metrics.METRICS`), the objective (the undiscounted sum of the
training reward along the rollout) and the wall time, compilation included.
"""

from __future__ import annotations

import time
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from aquajax import env, evaluate, metrics
from aquajax.baselines import control, dp, farm
from aquajax.discretise import Discretiser

NAMES = ("oracle", "mpc", "dp", "table_search", "dp_fine", "farm_table", "constant")
LABELS = {"oracle": "oracle (open loop)", "mpc": "MPC", "dp": "DP (table)", "table_search": "table search",
          "dp_fine": "DP (fine grid)",
          "farm_table": "farm table", "constant": "constant ration"}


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
    tank_temperature: float | None = None  # farm baselines' tank temperature; None = Topt within range


class Result(NamedTuple):
    rollout: evaluate.Rollout  # leaves (P, ...)
    metrics: dict  # name -> (P,)
    objective: np.ndarray  # (P,), undiscounted sum of rewards
    seconds: float  # wall time of all points, compilation included
    extra: dict  # baseline-specific (P, ...) arrays, e.g. "q" for dp, "f" for constant


def check_options(options: Options) -> None:
    """Raise ValueError (one line) on unusable baseline settings, before compiling."""
    unknown = [n for n in options.names if n not in NAMES]
    if unknown:
        raise ValueError(f"unknown baseline(s) {unknown}; allowed: {list(NAMES)}")
    if len(set(options.names)) != len(options.names):
        raise ValueError(f"baselines={list(options.names)} lists a baseline twice")
    for name, value in (("max_iter", options.solver.max_iter), ("mpc_max_iter", options.mpc_solver.max_iter),
                        ("restarts", options.solver.restarts),
                        ("mpc_window", options.mpc_window), ("dp_weights_per_bin", options.dp_weights_per_bin),
                        ("search_sweeps", options.search_sweeps)):
        if not (isinstance(value, int) and value >= 1):
            raise ValueError(f"baseline_options.{name}={value!r} must be an integer >= 1")
    for name, value in (("tol", options.solver.tol), ("mpc_tol", options.mpc_solver.tol), ("dp_tol", options.dp_tol), ("fine_dw", options.fine_dw)):
        if not (np.isfinite(value) and value > 0):
            raise ValueError(f"baseline_options.{name}={value!r} must be > 0")
    low, high = options.fine_range
    if not 0 < low < 1 < high:
        raise ValueError(f"baseline_options.fine_range={list(options.fine_range)} must satisfy 0 < low < 1 < high")
    farm.check_table(options.farm_upper_g, options.farm_percent)


def _timed(fn, *args):
    t0 = time.perf_counter()
    out = jax.block_until_ready(fn(*args))
    return jax.tree_util.tree_map(np.asarray, out), time.perf_counter() - t0


def _result(rollout, seconds, **extra) -> Result:
    m = metrics.summary(rollout.w, rollout.w_ref, rollout.ration)
    return Result(rollout=rollout, metrics={k: np.asarray(v) for k, v in m.items()},
                  objective=np.asarray(rollout.reward).sum(axis=-1), seconds=seconds, extra=extra)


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
    out: dict[str, Result] = {}
    per_point = lambda fn: jax.jit(jax.vmap(fn))  # noqa: E731
    temperature = jax.vmap(lambda p: farm.tank_temperature(p, options.tank_temperature))(env_params)

    def table_dp(p, g):
        model = dp.table_model(p, config, grid, options.dp_weights_per_bin, episode_end, max_steps)
        solution = dp.solve_table(model, g, options.dp_tol)
        return evaluate.greedy_rollout(solution.q, p, config, grid), solution

    for name in options.names:
        if name == "oracle":
            plan, s = _timed(per_point(lambda p: control.oracle(p, config, options.solver)), env_params)
            out[name] = _result(plan.rollout, s, iterations=plan.iterations)
        elif name == "mpc":
            fn = per_point(lambda p: control.mpc(p, config, options.mpc_window, options.mpc_solver))
            plan, s = _timed(fn, env_params)
            out[name] = _result(plan.rollout, s, iterations=plan.iterations)
        elif name == "dp":
            (rollout, solution), s = _timed(jax.jit(jax.vmap(table_dp)), env_params, gamma)
            out[name] = _result(rollout, s, q=solution.q, iterations=solution.iterations)
        elif name == "table_search":
            def search(p, g):
                _, solution = table_dp(p, g)
                policy = dp.search_table(jnp.argmax(solution.q, axis=-1), p, config, grid, options.search_sweeps)
                q = jax.nn.one_hot(policy, config.n_actions)
                return evaluate.greedy_rollout(q, p, config, grid), q
            (rollout, q), s = _timed(jax.jit(jax.vmap(search)), env_params, gamma)
            out[name] = _result(rollout, s, q=q)
        elif name == "dp_fine":
            w_grid = dp.fine_grid(env_params.w_ref, options.fine_dw, *options.fine_range)

            def fine(p):
                return dp.fine_rollout(dp.solve_fine(p, config, w_grid), p, config)
            rollout, s = _timed(per_point(fine), env_params)
            out[name] = _result(rollout, s, grid_points=np.full(len(rollout.w), len(w_grid)))
        elif name == "farm_table":
            upper, percent = (jnp.asarray(x) for x in farm.check_table(options.farm_upper_g, options.farm_percent))
            fn = per_point(lambda p, T: farm.table_rollout(p, config, upper, percent, T))
            rollout, s = _timed(fn, env_params, temperature)
            out[name] = _result(rollout, s)
        elif name == "constant":
            def constant(p, T):
                f = farm.constant_level(p, config, T)
                return farm.constant_rollout(p, config, f, T), f
            (rollout, f), s = _timed(per_point(constant), env_params, temperature)
            out[name] = _result(rollout, s, f=f)
    return out
