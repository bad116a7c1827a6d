"""Train a resolved setup (all grid points and seeds in one compiled call) and evaluate it.

    setup = config.resolve(cfg)
    results = pipeline.run(setup)            # list of PointResult, one per grid point
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from pathlib import Path
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from aquajax import config
from aquajax.baselines import dp, inverse, suite
from aquajax.evaluation import evaluate, metrics
from aquajax.evaluation.evaluate import Rollout
from aquajax.sim import env
from aquajax.tabular import policy, qlearning
from aquajax.training import runner, train


class PointResult(NamedTuple):
    """One grid point's results over its seeds. A deep learner (:mod:`aquajax.experiment.deeprun`) has no
    table: its ``q``, ``policy``, ``tried``, ``converged`` and ``policy_changes`` are None."""

    point: dict  # grid values of this point ({} without a grid)
    q: np.ndarray | None  # (seeds, S, A) trained tables
    policy: np.ndarray | None  # (seeds, S) int32, the action each table deploys (policy.deployed, evaluate.unvisited)
    tried: np.ndarray | None  # (seeds, S, A) bool, the entries training moved from their initial value
    episodes: np.ndarray  # (seeds,) episodes each run trained (a deep learner: its env steps // the culture period)
    converged: np.ndarray | None  # (seeds,) bool, stopping rule met before the episode budget
    policy_changes: np.ndarray | None  # (seeds, N) states whose greedy action changed per episode (-1 after stop)
    rollout: Rollout  # leaves (seeds, ...): greedy evaluation
    metrics: dict  # name -> (seeds,) values (metrics.METRICS)
    objective: np.ndarray  # (seeds,), undiscounted training reward of the greedy rollout
    baselines: dict  # baseline name -> BaselineResult of this point (only those that ran)
    dp_agreement: np.ndarray | None  # (seeds,), share of visited states where Q's greedy action is DP's


class BaselineResult(NamedTuple):
    rollout: Rollout  # one rollout (leaves unbatched)
    metrics: dict  # name -> float (metrics.METRICS)
    objective: float  # undiscounted sum of the training reward along the rollout
    seconds: float  # wall time of this baseline for all points of the call, compilation included


class RunInfo(NamedTuple):
    seconds: float  # wall time of training, compilation included
    compile_seconds: float  # estimated compilation time
    env_steps: int  # environment steps learnt from, over all runs
    runs: int


def _evaluate_one(q, params: train.TrainParams, static: train.TrainStatic, rule: str, harvest: bool):
    """One run's table: the policy it deploys (:func:`policy.deployed`), its rollout and metrics."""
    cfg, grid = static.env, static.grid
    if params.q0 is not None:  # a warm start (agent.q_init_from)
        q_initial = params.q0[: grid.n_states]
    else:
        q_initial = qlearning.initial_table(grid.n_states, cfg.n_actions, env.max_feed_actions(cfg),
                                            params.agent.q_init, params.agent.q_init_max_feed)
    model = inverse.state_actions(params.env, cfg, grid) if rule == "model" else None
    actions = policy.deployed(q, q_initial, grid, rule, model)
    rollout = evaluate.policy_rollout(actions, params.env, cfg, grid, harvest)
    return actions, policy.tried(q, q_initial), rollout, metrics.summary(rollout.w, rollout.w_ref, rollout.ration)


_evaluate_all = jax.jit(jax.vmap(_evaluate_one, in_axes=(0, 0, None, None, None)), static_argnums=(2, 3, 4))


def run(
    setup: config.Setup,
    progress: bool = True,
    checkpoint: Path | None = None,
    should_stop: Callable[[], bool] | None = None,
    after_training: Callable[[], None] | None = None,
    processes: int = 1,
) -> tuple[list[PointResult], RunInfo]:
    """Train every (grid point, seed) run together, evaluate each table greedily, and run the
    baselines of ``setup.baselines`` for every grid point.

    ``checkpoint``, ``should_stop`` and ``processes`` are passed to :func:`runner.fit` (resume
    from and write a checkpoint; stop between chunks on request; train in that many pinned
    processes); ``after_training`` is called once training is over, before evaluation and the
    baselines. The progress reports the median greedy MAPE over the runs (in pinned processes,
    over the first process's share) after every chunk as its learning signal.
    """
    params, keys, points = config.batch(setup)
    static = setup.static
    result = runner.fit(static, params, keys, progress=progress, checkpoint=checkpoint,
                        fingerprint=config.fingerprint(setup), should_stop=should_stop,
                        probe=functools.partial(greedy_signal, setup) if progress else None,
                        processes=processes)
    if after_training is not None:
        after_training()
    return results(setup, params, points, result)


def greedy_signal(setup: config.Setup, state: train.TrainState, params: train.TrainParams) -> str:
    """The progress's learning signal: the median over the runs of their greedy tables' MAPE."""
    mape = evaluate_tables(setup, params, train.tables(state))[3]["mape"]
    return f"greedy MAPE {float(np.median(np.asarray(mape))):.2f} % (median)"


def evaluate_tables(setup: config.Setup, params: train.TrainParams, q: jax.Array):
    """Tables ``q`` (R, S, A) (padded rows allowed) on their runs' systems: the policies they deploy
    (R, S), the entries they tried (R, S, A), their rollouts and metrics (leaves (R, ...))."""
    s = setup.static
    return _evaluate_all(q[:, : s.grid.n_states], params, s, setup.unvisited, setup.harvest_at_last_bins)


def results(setup: config.Setup, params: train.TrainParams, points: list[dict], result: runner.FitResult,
            baselines: dict[str, suite.Result] | None = None) -> tuple[list[PointResult], RunInfo]:
    """Evaluate a setup's trained batch (``result``, runs as :func:`config.batch` orders them) and
    gather its baselines (``baselines`` if given, e.g. shared between setups, else computed here)."""
    static = setup.static
    state = result.state
    q = train.tables(state)[:, : static.grid.n_states]
    deployed, tried, rollouts, scores = evaluate_tables(setup, params, q)
    deployed, tried = np.asarray(deployed), np.asarray(tried)
    episodes = np.asarray(state.episode)
    converged = np.asarray(train.converged(state.unchanged, params.agent.stop_patience))
    q = np.asarray(q)
    n = setup.seeds
    if baselines is None:
        baselines = run_baselines(setup, jax.tree_util.tree_map(lambda x: x[::n], params))  # one entry per point
    agreement = None
    if "dp" in baselines:
        visited = jax.vmap(dp.visited_states, in_axes=(0, None))(rollouts, static.grid)
        q_dp = np.repeat(baselines["dp"].extra["q"], n, axis=0)
        agreement = np.asarray(jax.vmap(dp.greedy_agreement)(q, q_dp, visited))
    out = []
    for i, point in enumerate(points):
        sl = slice(i * n, (i + 1) * n)
        out.append(PointResult(
            point=point,
            q=q[sl],
            policy=deployed[sl],
            tried=tried[sl],
            episodes=episodes[sl],
            converged=converged[sl],
            policy_changes=result.policy_changes[sl],
            rollout=jax.tree_util.tree_map(lambda x, sl=sl: np.asarray(x)[sl], rollouts),
            metrics={k: np.asarray(v)[sl] for k, v in scores.items()},
            objective=np.asarray(rollouts.reward).sum(axis=-1)[sl],
            baselines={name: _point_of(r, i) for name, r in baselines.items()},
            dp_agreement=None if agreement is None else agreement[sl],
        ))
    info = RunInfo(result.seconds, result.compile_seconds, int(result.env_steps.sum()), len(episodes))
    return out, info


def run_baselines(setup: config.Setup, points: train.TrainParams) -> dict[str, suite.Result]:
    """The baselines of ``setup.baselines`` at every point of ``points`` (leaves (points, ...))."""
    s = setup.static
    if not setup.baselines.names:
        return {}
    return suite.run(setup.baselines, points.env, points.agent.gamma, s.env, s.grid, s.episode_end, s.max_steps)


def point_baselines(setup: config.Setup) -> dict[str, BaselineResult]:
    """The baselines of ``setup.baselines`` on its one (nominal) point."""
    found = run_baselines(setup, jax.tree_util.tree_map(lambda x: jnp.asarray(x)[None], setup.params))
    return {name: _point_of(r, 0) for name, r in found.items()}


def _point_of(result: suite.Result, i: int) -> BaselineResult:
    """Point ``i`` of a batched baseline result."""
    return BaselineResult(
        rollout=jax.tree_util.tree_map(lambda x: np.asarray(x)[i], result.rollout),
        metrics={k: float(v[i]) for k, v in result.metrics.items()},
        objective=float(result.objective[i]),
        seconds=result.seconds,
    )
