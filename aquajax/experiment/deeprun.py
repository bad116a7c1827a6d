"""``aquajax-train learner=ppo``: rejax's deep agent trained on a resolved setup and judged
as a table is.

    setup = config.resolve(config.compose(["learner=ppo"]))
    results, info, policies = deeprun.run(setup)   # [PointResult] (one point), RunInfo, the policies
    deeprun.save(run_dir / deeprun.POLICY_FILE, policies)

Every seed trains in one jitted ``vmap`` (seed i from ``split(PRNGKey(seed), seeds)[i]``), in
``learner.chunks`` chunks: rejax's ``train(train_state=...)`` continues a train state for the
chunk's steps, so that progress (the deterministic policy's median MAPE over the seeds), a
checkpoint and a requested stop come between chunks, as for the tables.

The agent acts on a :class:`aquajax.learners.deep.deeprl.Fish` of the run's system: the action grid
(``learner.actions=grid``) or a continuous feeding level and tank temperature (``continuous``: the
agent acts in [-1, 1] per control, mapped onto the grid's bounds; ``continuous_bounds``: in the
controls' own units, clipped to them);
``learner.observe`` adds the day's water and the weighed weight's relative error to
``[w, t, w_ref]``. With ``train.disturbance=true`` each seed draws ``learner.cages`` cages from
the disturbance scenario (seed i from
``fold_in(PRNGKey(train.disturbance_seed), i)``, as the tables' cages) and every episode starts
on one of them at random. Evaluation is the deterministic policy's rollout (the most probable
action, the Gaussian's mean) on the nominal system, with the metrics and baselines of a table.
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any, NamedTuple

import jax
import numpy as np

from aquajax import config, learners
from aquajax.evaluation import metrics
from aquajax.experiment import pipeline
from aquajax.sim import env
from aquajax.training import checkpoint as ckpt
from aquajax.training import loop, runner

log = logging.getLogger("aquajax")
POLICY_FILE = "policy_params.npz"  # the run directory's deep policies: every seed's acting parameters


class Policies(NamedTuple):
    """A run's deep policies: the agent (settings and networks) and each seed's acting parameters."""

    algo: Any  # rejax's agent on the run's Fish
    fish: Any  # aquajax.learners.deep.deeprl.Fish
    params: dict  # deeprl.policy_of's leaves, a leading seed axis


def _deeprl():
    from aquajax.learners.deep import deeprl

    return deeprl


def fish_of(setup: config.Setup):
    """The setup's :class:`aquajax.learners.deep.deeprl.Fish` (nominal: no bank of cages)."""
    deeprl = _deeprl()
    seen = deeprl.Observation(**{name: name in setup.deep["observe"] for name in learners.OBSERVATIONS})
    actions = setup.deep["actions"]
    return deeprl.Fish(setup.static.env, setup.params.env, seen, continuous=actions != "grid",
                       unit_box=actions == "continuous")


def agent_of(setup: config.Setup, fish=None):
    """rejax's agent of the setup (``learner.rejax``) on ``fish`` (default :func:`fish_of`), its
    learning rate a schedule where ``learner.learning_rate_decay`` asks for one."""
    fish = fish_of(setup) if fish is None else fish
    algo = _deeprl().agent(setup.learner, fish, dict(setup.deep["rejax"], skip_initial_evaluation=True))
    if setup.deep["learning_rate_decay"] == "linear":
        import optax

        steps = gradient_steps(algo, setup.deep["rejax"]["total_timesteps"], setup.deep["chunks"])
        algo = algo.replace(learning_rate=optax.linear_schedule(algo.learning_rate, 0.0, steps))
    return algo


def gradient_steps(ppo, total: int, chunks: int) -> int:
    """The optimiser steps of each of PPO's networks over a run of ``total`` env steps per seed in
    ``chunks`` chunks: rollouts of ``num_envs x num_steps`` env steps per chunk, rounded up, each
    ``num_epochs`` passes of ``num_minibatches`` minibatches."""
    rollouts = math.ceil(chunk_steps(total, chunks) / (ppo.num_envs * ppo.num_steps))
    return chunks * rollouts * ppo.num_epochs * ppo.num_minibatches


def banks(setup: config.Setup):
    """Each seed's disturbed cages for training (leaves (seeds, cages, ...); the tables' draws,
    :func:`aquajax.config.training_systems`), or None."""
    if setup.train_disturbance is None:
        return None
    return config.training_systems(setup, env.repeated(setup.params.env, setup.seeds), 1, cages=setup.deep["cages"])


def chunk_steps(total: int, chunks: int) -> int:
    """The env steps per seed of one training chunk: ``ceil(total / chunks)``."""
    return -(-total // chunks)


def _chunk_agent(algo, total: int, chunks: int, fish):
    """The agent that trains one chunk of :func:`chunk_steps` steps from a given train state;
    its evaluation is the deterministic policy's MAPE on the nominal system."""
    steps = chunk_steps(total, chunks)
    deeprl = _deeprl()

    def mape(agent, ts, rng):
        r = deeprl.rollout(agent, deeprl.policy_of(agent, ts), fish, fish.default_params.env)
        return metrics.summary(r.w, r.w_ref, r.ration)["mape"]

    return algo.replace(total_timesteps=steps, eval_freq=steps, skip_initial_evaluation=True, eval_callback=mape)


def fit(setup: config.Setup, algo, progress: bool = True, checkpoint: Path | None = None,
        should_stop: Callable[[], bool] | None = None):
    """Train every seed of ``setup`` with ``algo``, chunk by chunk; (train states, seconds,
    compile seconds). ``checkpoint``: resumed from if it holds this configuration's state, written
    after every chunk; ``should_stop``: polled after every chunk (True: checkpoint, then
    :class:`aquajax.training.runner.Interrupted`)."""
    chunks, total = setup.deep["chunks"], setup.deep["rejax"]["total_timesteps"]
    nominal = algo.env_params
    bank = banks(setup)
    chunk = _chunk_agent(algo, total, chunks, algo.env)
    keys = jax.random.split(jax.random.PRNGKey(setup.seed), setup.seeds)
    def with_bank(agent, b):  # the seed's own cages (None: the nominal system, an empty pytree under vmap)
        return agent.replace(env_params=nominal.replace(bank=b))

    init = jax.jit(jax.vmap(lambda k, b: with_bank(algo, b).init_state(k)))
    step = jax.jit(jax.vmap(lambda ts, b: with_bank(chunk, b).train(train_state=ts)))
    states, done = init(keys, bank), 0
    fingerprint = config.fingerprint(setup)
    leaves = loop.resume(checkpoint, fingerprint, {k: list(v.shape) for k, v in ckpt.by_path(states, "state.").items()})
    if leaves is not None:
        states, done = ckpt.from_paths(states, leaves, "state."), int(leaves["chunks_done"])
        log.info("resuming from %s after %d/%d chunks", checkpoint, done, chunks)
    bar = loop.Progress(total, chunks, progress, int(np.asarray(states.global_step).max()), unit="env steps")
    t0 = time.perf_counter()
    took = []  # seconds of each chunk of this call (the first compiles)

    def one(k: int) -> bool:
        nonlocal states
        states, mape = step(states, bank)
        mape = np.asarray(jax.block_until_ready(mape)).reshape(setup.seeds, -1)[:, -1]
        took.append(time.perf_counter() - t0 - sum(took))
        if checkpoint is not None:
            ckpt.save(checkpoint, dict(ckpt.by_path(states, "state."), chunks_done=np.asarray(k + 1)),
                      {"fingerprint": fingerprint})
        bar.update(int(np.asarray(states.global_step).max()),
                   lambda: f"deterministic policy's MAPE {float(np.median(mape)):.2f} % (median over seeds)",
                   last=k + 1 == chunks)
        return True

    try:
        loop.run_chunks(one, done, chunks, should_stop,
                        lambda k: runner.Interrupted(k, chunks, checkpoint, unit="chunks"))
    finally:
        bar.close()
    compile_seconds = max(took[0] - float(np.median(took[1:])), 0.0) if len(took) > 1 else sum(took)
    return states, sum(took), compile_seconds


def run(setup: config.Setup, progress: bool = True, checkpoint: Path | None = None,
        should_stop: Callable[[], bool] | None = None, after_training: Callable[[], None] | None = None,
        ) -> tuple[list[pipeline.PointResult], pipeline.RunInfo, Policies]:
    """Train (:func:`fit`), then evaluate every seed's deterministic policy on the nominal system
    and run the setup's baselines: the run's one :class:`aquajax.experiment.pipeline.PointResult` (no table
    fields), its :class:`aquajax.experiment.pipeline.RunInfo` and its :class:`Policies`."""
    deeprl = _deeprl()
    algo = agent_of(setup)
    states, seconds, compile_seconds = fit(setup, algo, progress, checkpoint, should_stop)
    if after_training is not None:
        after_training()
    found = Policies(algo, algo.env, jax.device_get(deeprl.policies(algo, states)))
    steps = np.asarray(states.global_step, np.int64)
    result = judge(setup, found, steps // setup.static.env.horizon)
    return [result], pipeline.RunInfo(seconds, compile_seconds, int(steps.sum()), setup.seeds), found


def judge(setup: config.Setup, found: Policies, episodes: np.ndarray) -> pipeline.PointResult:
    """The deterministic policies' rollouts and metrics on the nominal system, beside the baselines."""
    rollouts = jax.device_get(_deeprl().rollouts(found.algo, found.params, found.fish, setup.params.env))
    scores = {k: np.asarray(v) for k, v in metrics.summary(rollouts.w, rollouts.w_ref, rollouts.ration).items()}
    baselines = pipeline.point_baselines(setup)
    return pipeline.PointResult(
        point={}, q=None, policy=None, tried=None, episodes=np.asarray(episodes), converged=None,
        policy_changes=None, rollout=rollouts, metrics=scores, objective=np.asarray(rollouts.reward).sum(axis=-1),
        baselines=baselines, dp_agreement=None)


def save(path: Path, found: Policies) -> None:
    """``POLICY_FILE``: every seed's acting parameters by their path (npz, no pickle)."""
    np.savez_compressed(path, **ckpt.by_path(found.params, "policy."))


def load(path: Path, setup: config.Setup) -> Policies:
    """The :class:`Policies` of a run directory's ``POLICY_FILE``, on the run's setup."""
    deeprl = _deeprl()
    algo = agent_of(setup)
    template = jax.eval_shape(jax.vmap(lambda k: deeprl.policy_of(algo, algo.init_state(k))),
                              jax.random.split(jax.random.PRNGKey(0), setup.seeds))
    with np.load(path) as data:
        leaves = {k: data[k] for k in data.files}
    return Policies(algo, algo.env, ckpt.from_paths(template, leaves, "policy."))
