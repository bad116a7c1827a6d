"""Train a resolved setup (all grid points and seeds in one compiled call) and evaluate it.

    setup = config.resolve(cfg)
    results = pipeline.run(setup)            # list of PointResult, one per grid point
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import numpy as np

from aquajax import config, evaluate, train
from aquajax.evaluate import Rollout


class PointResult(NamedTuple):
    point: dict  # grid values of this point ({} without a grid)
    q: np.ndarray  # (seeds, S, A) trained tables
    episodes: np.ndarray  # (seeds,) episodes each run trained
    converged: np.ndarray  # (seeds,) bool, stopping rule met before the episode budget
    policy_changes: np.ndarray  # (seeds, N) states whose greedy action changed per episode (-1 after stop)
    rollout: Rollout  # leaves (seeds, ...): greedy evaluation
    metrics: dict  # name -> (seeds,) values (metrics.METRICS)


class RunInfo(NamedTuple):
    seconds: float  # wall time of training, compilation included
    compile_seconds: float  # estimated compilation time
    env_steps: int  # environment steps taken over all runs
    runs: int


def run(setup: config.Setup, progress: bool = True) -> tuple[list[PointResult], RunInfo]:
    """Train every (grid point, seed) run together, then evaluate each table greedily."""
    params, keys, points = config.batch(setup)
    static = setup.static
    result = train.fit(static, params, keys, progress=progress)
    state = result.state
    q = train.tables(state, static)
    rollouts, metrics = jax.jit(
        jax.vmap(evaluate.evaluate, in_axes=(0, 0, None, None, None)), static_argnums=(2, 3, 4)
    )(q, params.env, static.env, static.grid, setup.harvest_at_last_bins)
    episodes = np.asarray(state.episode)
    patience = np.asarray(params.agent.stop_patience)
    converged = (patience > 0) & (np.asarray(state.unchanged) >= patience)
    q = np.asarray(q)
    out, n = [], setup.seeds
    for i, point in enumerate(points):
        sl = slice(i * n, (i + 1) * n)
        out.append(PointResult(
            point=point,
            q=q[sl],
            episodes=episodes[sl],
            converged=converged[sl],
            policy_changes=result.policy_changes[sl],
            rollout=jax.tree_util.tree_map(lambda x, sl=sl: np.asarray(x)[sl], rollouts),
            metrics={k: np.asarray(v)[sl] for k, v in metrics.items()},
        ))
    steps_per_episode = static.max_steps * static.n_envs
    info = RunInfo(result.seconds, result.compile_seconds,
                   int(episodes.sum()) * steps_per_episode, len(episodes))
    return out, info
