"""A trained table keeps learning from a farm's records, greedily, without exploring.

The records (:mod:`aquajax.farm.records`) weigh the fish now and then and log the ration every day. The
days between two weighings become daily transitions of the table's MDP: the weight of each day is
interpolated log-linearly between the weighings around it (constant relative growth, the model's
shape between two close weighings), the day's ration becomes the feeding level it is at that
weight, mapped to the nearest level of the table's grid (for tanks, the records' temperature to
the nearest of the grid's temperatures, else the model's), and the reward is the env's for that
day (:func:`aquajax.sim.env.reward`). Each table then takes one Q-learning step per logged day, in
the order of the days (:func:`aquajax.tabular.qlearning.td_error`: off-policy, so the farm's own rations
teach it, whatever learner trained the table), with the run's ``agent.alpha`` and ``agent.gamma``
(``online.alpha`` to change the step). No action is chosen here: nothing explores.
:func:`model_update` is the model-based variant: every action of a logged day's state backed up
from the model, scaled by the growth the farm's weighings showed that day.

Only daily decision steps (``env.step_days=1``) are supported.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from aquajax import config
from aquajax.evaluation import shielding
from aquajax.farm import records
from aquajax.sim import env, growth
from aquajax.tabular import discretise, qlearning

Array = jax.Array


class Logged(NamedTuple):
    """The farm's days as transitions (N,) of the table's MDP."""

    s: np.ndarray  # int, state of the day
    a: np.ndarray  # int, the grid action nearest the day's ration (and temperature)
    r: np.ndarray  # float, the env's reward
    s_next: np.ndarray  # int, the next day's state
    discount: np.ndarray  # float, 0 where the episode ends, else 1 (times gamma in the update)


def daily_weights(rec: records.Records) -> np.ndarray:
    """The weight (D,) g on each day of the records: the weighings, log-linear in between."""
    at = np.flatnonzero(rec.weighed)
    return np.exp(np.interp(np.arange(len(rec.day)), at, np.log(rec.weight[at])))


def weighing_interval(rec: records.Records) -> int:
    """The records' usual days between two weighings (their median; the next weighing's distance
    by default)."""
    return int(round(float(np.median(np.diff(rec.day[rec.weighed])))))


def transitions(setup: config.Setup, rec: records.Records, model: env.EnvParams) -> Logged:
    """The records' days inside the culture period as transitions of ``setup``'s MDP."""
    if float(np.asarray(model.step_days)) != 1.0:
        raise ValueError(f"records: online learning needs daily decisions; this run's env.step_days="
                         f"{float(np.asarray(model.step_days)):g}")
    cfg = setup.static.env
    first = int(np.asarray(setup.reference.day)[0])
    w = daily_weights(rec)
    t = rec.day - first
    keep = (t >= 0) & (t < cfg.horizon)
    keep[-1] = False  # the last day has no next day
    rows = np.flatnonzero(keep)
    T = np.full(len(rows), float(np.asarray(model.temperatures)[0]))
    if "temperature" in rec.water:
        T = rec.water["temperature"][rows]
    f32 = lambda x: jnp.asarray(x, jnp.float32)  # noqa: E731
    found = days_logged(f32(w[rows]), f32(w[rows + 1]), jnp.asarray(t[rows], jnp.int32), f32(rec.feed_g[rows]),
                        f32(T), model, cfg, setup.static.grid)
    return Logged(*(np.asarray(x) for x in found))


def days_logged(w: Array, w_next: Array, t: Array, feed_g: Array, T: Array, model: env.EnvParams,
                cfg: env.EnvConfig, grid: discretise.Discretiser) -> Logged:
    """Logged days (N,) as transitions (pure; jittable): fish of ``w`` g on step ``t`` fed ``feed_g``
    g per fish, at ``T`` degC (read for tanks only), weighing ``w_next`` g the next day."""
    levels = model.feed_levels
    f = feed_g / growth.daily_ration(w, 1.0, model.growth)
    i_feed = jnp.abs(levels[None, :] - f[:, None]).argmin(axis=1)
    i_temp = jnp.zeros_like(i_feed)
    if cfg.system == "tank":
        i_temp = jnp.abs(model.temperatures[None, :] - T[:, None]).argmin(axis=1)
    r, _ = env.reward(w, w_next, t, levels[i_feed], model, cfg)
    return Logged(s=discretise.state_index(w, t, grid), a=i_feed * cfg.n_temp + i_temp, r=r,
                  s_next=discretise.state_index(w_next, t + 1, grid),
                  discount=jnp.where(t + 1 >= cfg.horizon, 0.0, 1.0))


@jax.jit
def update(q: Array, logged: Logged, alpha: Array, gamma: Array) -> Array:
    """``q`` (S, A) after one Q-learning step per logged transition, in order."""
    def one(q, tr):
        s, a, r, s_next, discount = tr
        error = qlearning.td_error(q[s], a, r, gamma * discount, q[s_next])
        return q.at[s, a].add(alpha * error), None

    if logged.s.shape[0] == 0:
        return q
    return jax.lax.scan(one, q, tuple(jnp.asarray(x) for x in logged))[0]


def model_update(q: Array, w: Array, w_next: Array, t: Array, feed_g: Array, T: Array, alpha: Array, gamma: Array,
                 model: env.EnvParams, cfg: env.EnvConfig, grid: discretise.Discretiser,
                 initial: Array | None = None) -> Array:
    """``q`` (S, A) after one backup of every action of each logged day's state, in the days' order
    (pure; jittable; the days as :func:`days_logged`'s). An action's next weight is the model's for
    that action times the day's growth bias, the weighed next weight over the model's for the ration
    fed; its reward is the env's; its target bootstraps greedily (Q-learning). So the actions the
    farm did not take are re-valued with the farm's growth too, not left at their training values.
    ``initial`` (S, A): the table training started from; given, a target bootstraps from the learnt
    entries of the next state only (those no longer at their initial value, which lies above every
    learnt one), and an action whose next state has none keeps its value."""
    actions = jnp.arange(cfg.n_actions, dtype=jnp.int32)

    def one(q, day):
        w_d, w_next_d, t_d, grams, T_d = day
        state = env.EnvState(w=w_d, t=t_d, feed=jnp.zeros_like(w_d))
        def predict(f, temp):
            return shielding.predicted(state, f, temp, shielding.held(f, temp), model, cfg, 1)

        bias = w_next_d / predict(grams / growth.daily_ration(w_d, 1.0, model.growth), T_d)
        f_a, T_a = jax.vmap(lambda a: env.controls(a, state, model, cfg))(actions)
        w_a = jax.vmap(predict)(f_a, T_a) * bias
        r_a, _ = env.reward(w_d, w_a, t_d, f_a, model, cfg)
        s, s_next = discretise.state_index(w_d, t_d, grid), discretise.state_index(w_a, t_d + 1, grid)
        discount = jnp.where(t_d + 1 >= cfg.horizon, 0.0, 1.0)
        ahead = q[s_next]  # (A, A): the next state's row of each action
        learnt = jnp.ones_like(ahead, bool) if initial is None else ahead != initial[s_next]
        value = jnp.where(learnt, ahead, -jnp.inf).max(axis=-1)
        backed_up = learnt.any(axis=-1) | (discount == 0)
        target = r_a + gamma * discount * jnp.where(backed_up, value, 0.0)
        return q.at[s].add(jnp.where(backed_up, alpha * (target - q[s]), 0.0)), None

    return jax.lax.scan(one, q, (w, w_next, t, feed_g, T))[0]


def learn(setup: config.Setup, q_tables: np.ndarray, rec: records.Records, model: env.EnvParams,
          alpha: float | None = None) -> tuple[np.ndarray, dict]:
    """Every table (seeds, S, A) after learning from the records; and a summary."""
    logged = transitions(setup, rec, model)
    step = float(setup.params.agent.alpha) if alpha is None else alpha
    if not 0 < step <= 1:
        raise ValueError(f"online.alpha={step} must be in (0, 1]")
    gamma = jnp.float32(setup.params.agent.gamma)
    logged_j = Logged(*(jnp.asarray(x) for x in logged))
    updated = np.stack([np.asarray(update(jnp.asarray(q), logged_j, jnp.float32(step), gamma)) for q in q_tables])
    changed = [int(np.sum(u != q)) for u, q in zip(updated, np.asarray(q_tables), strict=True)]
    return updated, {"records": rec.path, "transitions": int(len(logged.s)), "alpha": step,
                     "gamma": float(gamma), "entries_changed": changed}


def write(where: Path, q_tables: np.ndarray, summary: dict) -> None:
    """``where/q_tables.npz`` (``q``: (seeds, S, A)) and ``where/online.json``."""
    where.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(where / "q_tables.npz", q=q_tables)
    (where / "online.json").write_text(json.dumps(summary, indent=2) + "\n")
