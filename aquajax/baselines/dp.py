"""Dynamic programming under the growth model: on the learner's own table, and on a fine grid.

**Table DP** (``solve_table``): value iteration on the Q-learner's MDP, the
same (weight bin, time bin) states, action grid, reward and discount. A state
aggregates many (weight, day) pairs, so its transition is taken from the model
at representative points: ``weights_per_bin`` weights evenly inside the bin
(sub-interval centres; the open top bin is sampled over one ``dw`` above its
edge) times every decision day of the time bin, each weighted equally. Each
(state, action) then has a distribution over next states and a mean reward, and

    Q(s, a) = mean_k [ r_k + gamma (1 - terminal_k) max_a' Q(s'_k, a') ]

is solved exactly, time bin by time bin from the last (a step stays in its
time bin or enters the next), each by fixed-point iteration to ``tol``. Its
greedy table has the Q-table's shape and is judged by the same greedy rollout.
It is the optimal table of the sampled MDP, which assumes the fish spread
evenly over each bin, not the best table for the rollout: where the greedy
trajectory actually runs, along a narrow band of each bin, the values are not
those it solved for, and table search beats it (default cage task: MAPE
0.94 % against the table DP's 7.58 %, docs/baselines.md).

**Table search** (``search_table``) starts from the table DP's table and
improves it where it matters: day by day along the current greedy rollout, it
tries every action in the state of that day and keeps the one whose whole
rollout collects the most undiscounted reward, for ``sweeps`` passes. Its
result is a table a learner could hold, so Q-learning falling short of it is
Q-learning's shortfall, not the table's.

**Fine DP** (``solve_fine``): backward induction over days on a fine weight
grid (``dw`` g), the same action grid, undiscounted like the oracle, with
linear interpolation of the value between grid points (clamped at the grid's
ends). Acting greedily on it (one-step look-ahead at the measured weight) is
the best feedback policy of this action grid under the model.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp

from aquajax.evaluation import evaluate
from aquajax.evaluation.evaluate import Rollout
from aquajax.sim import env
from aquajax.tabular import discretise
from aquajax.tabular.discretise import Discretiser

Array = jax.Array


class TableModel(NamedTuple):
    """Sampled transitions of the learner's MDP; K = weights_per_bin x dt samples per state."""

    reward: Array  # (Tb, Wb, A, K), reward of each sample
    next_wbin: Array  # (Tb, Wb, A, K), int32, weight bin after the step
    same_tbin: Array  # (Tb, Wb, A, K), bool, the step stays in its time bin
    carry_on: Array  # (Tb, Wb, A, K), 1 - terminal
    weight: Array  # (Tb, Wb, K), 1 for a sample on a decision day, else 0


class TableSolution(NamedTuple):
    q: Array  # (S, A), optimal action values of the table MDP (flat state index)
    iterations: Array  # (Tb,), int32, fixed-point iterations per time bin


def table_model(
    params: env.EnvParams,
    config: env.EnvConfig,
    grid: Discretiser,
    weights_per_bin: int,
    episode_end: str = "fixed",
    max_steps: int | None = None,
) -> TableModel:
    """Sample the model at representative points of every state (see the module docstring).

    ``episode_end`` and ``max_steps`` are the trainer's, and the environment's episode end
    (:func:`aquajax.sim.env.episode_over`) decides which sampled steps are terminal: with "fixed"
    the step into the end of the culture period; with "last_bins" the harvest on the grid's
    last time and weight bin, and the ``max_steps`` cap (a finite horizon: no value beyond it).
    """
    config = env.with_episode_end(config, episode_end, max_steps)
    params = env.with_harvest(params, discretise.harvest(grid))
    frac = (jnp.arange(weights_per_bin) + 0.5) / weights_per_bin
    w = grid.w_min + (jnp.arange(grid.n_wbins)[:, None] + frac) * grid.dw  # (Wb, Kw)
    t = jnp.arange(grid.n_tbins)[:, None] * grid.dt + jnp.arange(grid.dt)  # (Tb, dt)
    w = jnp.broadcast_to(w[None, :, :, None], (grid.n_tbins, grid.n_wbins, weights_per_bin, grid.dt))
    t = jnp.broadcast_to(t[:, None, None, :], w.shape).astype(jnp.int32)
    w, t = w.reshape(grid.n_tbins, grid.n_wbins, -1), t.reshape(grid.n_tbins, grid.n_wbins, -1)
    return _assemble(params, config, grid, w, t)


def _assemble(params, config, grid, w, t) -> TableModel:
    """Step every sample (Tb, Wb, K) with every action and bin the outcomes."""

    w_next, r, done = (jnp.moveaxis(x, -1, 2) for x in all_actions(w, t, params, config))  # (Tb, Wb, A, K)
    t_next = jnp.broadcast_to(t[:, :, None, :] + 1, w_next.shape)
    tb = jnp.arange(grid.n_tbins)[:, None, None, None]
    return TableModel(
        reward=r,
        next_wbin=discretise.weight_bin(w_next, grid),
        same_tbin=discretise.time_bin(t_next, grid) == tb,
        carry_on=1.0 - done.astype(jnp.float32),
        weight=(t < config.episode_steps).astype(jnp.float32),
    )


def _backward(model: TableModel, gamma: Array, tol: float, max_iter: int, policy: Array | None):
    """Solve the table MDP bin by bin from the last time bin; ``policy`` (Tb, Wb) fixes the
    action (policy evaluation) instead of maximising. Returns Q (Tb, Wb, A) and iterations (Tb,)."""
    weight = model.weight[:, :, None, :]  # (Tb, Wb, 1, K)
    norm = jnp.maximum(jnp.sum(weight, axis=-1), 1.0)

    def solve_bin(v_later: Array, b: Array):
        r, nw, same, go = (x[b] for x in (model.reward, model.next_wbin, model.same_tbin, model.carry_on))
        wb = weight[b]
        # Q = base + P v_here: the samples' mean reward and value of the later bin, and the
        # (Wb, A, Wb) matrix of the discounted probabilities of staying in the bin.
        base = jnp.sum(wb * (r + gamma * go * jnp.where(same, 0.0, v_later[nw])), axis=-1) / norm[b]
        n_wbins, n_actions = r.shape[:2]
        rows = jnp.broadcast_to(jnp.arange(n_wbins)[:, None, None], nw.shape)
        cols = jnp.broadcast_to(jnp.arange(n_actions)[None, :, None], nw.shape)
        stay = jnp.zeros((n_wbins, n_actions, n_wbins), jnp.float32).at[rows, cols, nw].add(
            wb * gamma * go * same / norm[b][..., None])

        def q_of(v_here):
            return base + stay @ v_here

        def value(q):
            if policy is None:
                return jnp.max(q, axis=-1)
            return jnp.take_along_axis(q, policy[b][:, None], axis=-1)[:, 0]

        def body(carry):
            v, _, i = carry
            v_new = value(q_of(v))
            return v_new, jnp.max(jnp.abs(v_new - v)), i + 1

        def going_on(carry):
            _, change, i = carry
            return (change > tol) & (i < max_iter)

        v0 = jnp.zeros_like(v_later)
        v, _, iterations = jax.lax.while_loop(going_on, body, (v0, jnp.inf, jnp.zeros((), jnp.int32)))
        return v, (q_of(v), iterations)

    n_tbins, n_wbins = model.weight.shape[:2]
    _, (q, iterations) = jax.lax.scan(
        solve_bin, jnp.zeros((n_wbins,), jnp.float32), jnp.arange(n_tbins), reverse=True
    )
    return q, iterations


def solve_table(model: TableModel, gamma: Array, tol: float = 1e-6, max_iter: int = 10_000) -> TableSolution:
    """Optimal action values of the table MDP (value iteration, see the module docstring)."""
    q, iterations = _backward(model, gamma, tol, max_iter, None)
    return TableSolution(q=q.reshape(-1, q.shape[-1]), iterations=iterations)


def table_policy_value(model: TableModel, policy: Array, gamma: Array, tol: float = 1e-6,
                       max_iter: int = 10_000) -> Array:
    """State values (S,) of a fixed table policy (S,) (action indices) on the table MDP."""
    n_tbins, n_wbins = model.weight.shape[:2]
    q, _ = _backward(model, gamma, tol, max_iter, policy.reshape(n_tbins, n_wbins))
    v = jnp.take_along_axis(q, policy.reshape(n_tbins, n_wbins)[..., None], axis=-1)[..., 0]
    return v.reshape(-1)


def search_table(policy: Array, params: env.EnvParams, config: env.EnvConfig, grid: Discretiser,
                 sweeps: int) -> Array:
    """Coordinate ascent on a table policy (S,) along its greedy rollout (see the module docstring)."""

    def objective(p):
        return jnp.sum(evaluate.policy_rollout(p, params, config, grid).reward)

    def improve(t, p):
        rollout = evaluate.policy_rollout(p, params, config, grid)
        s = discretise.state_index(rollout.w[t % config.horizon], t % config.horizon, grid)
        trials = jax.vmap(lambda a: p.at[s].set(a))(jnp.arange(config.n_actions, dtype=p.dtype))
        best = jnp.argmax(jax.vmap(objective)(trials))
        return trials[best]

    return jax.lax.fori_loop(0, sweeps * config.horizon, improve, policy)


class FineSolution(NamedTuple):
    w_grid: Array  # (G,), weight grid, g
    value: Array  # (H + 1, G), optimal undiscounted value-to-go on each day (0 on the last)


def fine_grid(w_ref: Array, dw: float, low: float, high: float) -> Array:
    """Weights from ``low`` x min(w_ref) to ``high`` x max(w_ref) every ``dw`` g (static count)."""
    lo, hi = low * float(jnp.min(w_ref)), high * float(jnp.max(w_ref))
    n = int((hi - lo) / dw) + 1
    return lo + dw * jnp.arange(n, dtype=jnp.float32)


def all_actions(w: Array, t: Array, params: env.EnvParams, config: env.EnvConfig):
    """(weight after the step, reward, episode over) of every action, each (..., A), at weights
    ``w`` on days ``t`` (broadcast against ``w``)."""

    def one(a):
        state = env.EnvState(w=w, t=jnp.broadcast_to(t, w.shape).astype(jnp.int32), feed=jnp.zeros_like(w))
        _, nxt, r, done, _ = env.step(None, state, a, params, config)
        return nxt.w, r, done

    return jax.vmap(one, out_axes=-1)(jnp.arange(config.n_actions, dtype=jnp.int32))


def solve_fine(params: env.EnvParams, config: env.EnvConfig, w_grid: Array) -> FineSolution:
    """Backward induction over the culture period on ``w_grid`` (see the module docstring)."""

    def day(v_next: Array, t: Array):
        w_next, r, _ = all_actions(w_grid, t, params, config)
        q = r + jnp.interp(w_next, w_grid, v_next)
        v = jnp.max(q, axis=-1)
        return v, v

    last = jnp.zeros_like(w_grid)
    _, values = jax.lax.scan(day, last, jnp.arange(config.horizon, dtype=jnp.int32), reverse=True)
    return FineSolution(w_grid=w_grid, value=jnp.concatenate([values, last[None]]))


def fine_action(solution: FineSolution, state: env.EnvState, params: env.EnvParams, config: env.EnvConfig) -> Array:
    """The action (int32) greedy on the fine value function in ``state``: one-step look-ahead."""
    w_next, r, _ = all_actions(state.w, state.t, params, config)
    v_next = jnp.interp(w_next, solution.w_grid, solution.value[state.t + 1])
    return jnp.argmax(r + v_next).astype(jnp.int32)


def fine_rule(solution: FineSolution, params: env.EnvParams, config: env.EnvConfig):
    """decide(state) -> (f, T): the controls of :func:`fine_action`'s action on ``params``."""
    return lambda state: env.controls(fine_action(solution, state, params, config), state, params, config)


def fine_rollout(solution: FineSolution, params: env.EnvParams, config: env.EnvConfig,
                 plant: env.EnvParams | None = None) -> Rollout:
    """Act greedily on the fine value function (one-step look-ahead at the measured weight)."""
    plant = params if plant is None else plant

    def decide(memory, state):
        f, T = env.controls(fine_action(solution, state, params, config), state, params, config)
        return memory, f, T

    rollout, _ = evaluate.control_rollout(decide, None, plant, config)
    return rollout


def fine_table(solution: FineSolution, params: env.EnvParams, config: env.EnvConfig, grid: Discretiser) -> Array:
    """The fine DP's action values on the learner's table (S, A): for each state, at its weight
    bin's centre on the first day of its time bin, the step's reward plus the fine value of the
    weight it leads to (:func:`solve_fine`'s one-step look-ahead, undiscounted). A warm start for a
    learner's table (``agent.q_init_from=fine_dp``)."""
    w = grid.w_min + grid.dw * (jnp.arange(grid.n_wbins, dtype=jnp.float32) + 0.5)  # (W,)
    t = jnp.minimum(jnp.arange(grid.n_tbins, dtype=jnp.int32) * grid.dt, config.horizon - 1)  # (Tb,)
    w_next, r, _ = all_actions(jnp.broadcast_to(w, (grid.n_tbins, grid.n_wbins)), t[:, None], params, config)
    v_next = jax.vmap(lambda wn, day: jnp.interp(wn, solution.w_grid, solution.value[day + 1]))(w_next, t)
    return (r + v_next).reshape(grid.n_states, config.n_actions)


def greedy_agreement(q_learned: Array, q_dp: Array, visited: Array) -> Array:
    """Share of the ``visited`` states (any shape of flat indices) where two tables' greedy actions agree."""
    a = jnp.argmax(q_learned[visited], axis=-1)
    b = jnp.argmax(q_dp[visited], axis=-1)
    return jnp.mean((a == b).astype(jnp.float32))


def visited_states(rollout: Rollout, grid: Discretiser) -> Array:
    """Flat state index of every decision of a rollout (D - 1,)."""
    t = jnp.arange(rollout.f.shape[-1], dtype=jnp.int32)
    return discretise.state_index(rollout.w[..., :-1], t, grid)
