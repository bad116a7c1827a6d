"""Model-based optimal control through the growth model: the open-loop oracle and MPC.

Both maximise the learner's own reward (same kind, lambda and timing), summed
over the days without discounting, by L-BFGS (optax) on unconstrained logits z
mapped into the action bounds by a sigmoid:

    f = f_lo + (f_hi - f_lo) * sigmoid(z_f),   T = T_lo + (T_hi - T_lo) * sigmoid(z_T)

with [f_lo, f_hi] the range of the feeding grid and [T_lo, T_hi] that of the
tank's temperature grid (a cage's temperature is the water's). A solve stops
when the gradient norm in z falls below ``tol`` or after ``max_iter`` L-BFGS
iterations, and starts again from its solution ``restarts`` times.

- **oracle**: the daily schedule over the whole culture period from the
  stocking weight; it sees the model, so no policy of the same bounds can
  collect more reward undisturbed.
- **mpc**: each day, from the weight measured that day, re-plan the next
  ``window`` days (warm-started from yesterday's plan shifted by one day, its
  logits clipped to +-``LOGIT_LIMIT`` so that no day starts stuck at a bound) and
  apply the first; the planner uses the nominal model, the plant may differ.
"""

from __future__ import annotations

from functools import partial
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
import optax
import optax.tree_utils as otu

from aquajax.evaluation import evaluate
from aquajax.evaluation.evaluate import Rollout
from aquajax.sim import env, growth

Array = jax.Array


class SolverOptions(NamedTuple):
    """Stopping rule of one L-BFGS solve (static)."""

    max_iter: int = 500  # L-BFGS iterations at most, per start
    tol: float = 1e-5  # stop once the gradient norm in logit space is below this
    restarts: int = 1  # solves in a row, each from the last one's solution with a fresh L-BFGS memory


class Plan(NamedTuple):
    rollout: Rollout  # the schedule applied to the plant
    objective: Array  # (), undiscounted sum of rewards of the rollout
    iterations: Array  # (), L-BFGS iterations (oracle) or their total over the days (MPC)


def controls_from_logits(z: Array, state: env.EnvState, params: env.EnvParams, config: env.EnvConfig):
    """Feeding level and temperature (degC) from logits ``z`` (2,) within the action bounds."""
    f_lo, f_hi = params.feed_levels[0], params.feed_levels[-1]
    f = f_lo + (f_hi - f_lo) * jax.nn.sigmoid(z[0])
    if config.system == "tank":
        T_lo, T_hi = params.temperatures[0], params.temperatures[-1]
        T = T_lo + (T_hi - T_lo) * jax.nn.sigmoid(z[1])
    else:
        T = env.exogenous_temperature(state, params)
    return f, T


def plan_return(z: Array, state: env.EnvState, params: env.EnvParams, config: env.EnvConfig) -> Array:
    """Undiscounted reward of applying logits ``z`` (L, 2) from ``state`` for L days (days past
    the culture period count nothing).

    Differentiable in ``z`` and ``state.w`` by the adjoint recursion of the weight (see
    :func:`_plan_return_vjp`); ``params`` and ``state.t`` are held constant (no gradient).
    """
    return _plan_total(z, state.w, jax.lax.stop_gradient(state.t), jax.lax.stop_gradient(params), config)


def _day(w: Array, z_t: Array, t: Array, params: env.EnvParams, config: env.EnvConfig):
    """(weight after the day, its reward) from weight ``w`` on day ``t`` under logits ``z_t`` (2,)."""
    s = env.EnvState(w=w, t=t, feed=jnp.zeros_like(w))
    f, T = controls_from_logits(z_t, s, params, config)
    _, nxt, r, _, _ = env.apply_controls(s, f, T, params, config)
    return nxt.w, jnp.where(t < config.horizon, r, 0.0)


def _trajectory(z, w0, t0, params, config):
    """Weights before each day (L,) and the rewards (L,) of the plan ``z`` (L, 2)."""

    def body(w, zt_t):
        z_t, t = zt_t
        w_next, r = _day(w, z_t, t, params, config)
        return w_next, (w, r)

    days = t0 + jnp.arange(z.shape[0], dtype=jnp.int32)
    _, (w, r) = jax.lax.scan(body, w0, (z, days))
    return w, r, days


@partial(jax.custom_vjp, nondiff_argnums=(4,))
def _plan_total(z, w0, t0, params, config):
    return jnp.sum(_trajectory(z, w0, t0, params, config)[1])


def _plan_total_fwd(z, w0, t0, params, config):
    w, r, days = _trajectory(z, w0, t0, params, config)
    return jnp.sum(r), (z, w, days, params)


def _plan_return_vjp(config, residuals, g):
    """Gradient of the plan's reward by the adjoint of the weight recursion w' = F(w, z_t, t).

    With the local derivatives of every day's (F, r) in (w, z_t), taken at once over the days of
    the forward pass, lam_t = dr_t/dw_t + lam_{t+1} dF_t/dw_t (lam_L = 0) and
    dJ/dz_t = dr_t/dz_t + lam_{t+1} dF_t/dz_t: one scalar backward recursion instead of the
    reverse pass of the whole step."""
    z, w, days, params = residuals
    local = jax.vmap(jax.jacfwd(lambda w_t, z_t, t: _day(w_t, z_t, t, params, config), argnums=(0, 1)))
    (dF_dw, dF_dz), (dr_dw, dr_dz) = local(w, z, days)

    def back(lam_next, d):
        F_w, F_z, r_w, r_z = d
        return r_w + lam_next * F_w, r_z + lam_next * F_z

    lam0, grad_z = jax.lax.scan(back, jnp.zeros((), w.dtype), (dF_dw, dF_dz, dr_dw, dr_dz), reverse=True)
    return g * grad_z, g * lam0, None, None


_plan_total.defvjp(_plan_total_fwd, _plan_return_vjp)


def minimise(loss, z0: Array, options: SolverOptions) -> tuple[Array, Array]:
    """L-BFGS (optax, zoom line search) on ``loss`` from ``z0``, ``options.restarts`` times in a row
    (a restart drops curvature pairs that float32 rounding has spoilt); returns (z, total iterations)."""

    def again(_, carry):
        z, total = carry
        z, iterations = _lbfgs(loss, z, options)
        return z, total + iterations

    return jax.lax.fori_loop(0, options.restarts, again, (z0, jnp.zeros((), jnp.int32)))


def _lbfgs(loss, z0: Array, options: SolverOptions) -> tuple[Array, Array]:
    opt = optax.lbfgs()
    value_and_grad = optax.value_and_grad_from_state(loss)

    def step(carry):
        z, state = carry
        value, grad = value_and_grad(z, state=state)
        updates, state = opt.update(grad, state, z, value=value, grad=grad, value_fn=loss)
        return optax.apply_updates(z, updates), state

    def going_on(carry):
        _, state = carry
        count = otu.tree_get(state, "count")
        norm = otu.tree_norm(otu.tree_get(state, "grad"))
        return (count == 0) | ((count < options.max_iter) & (norm >= options.tol))

    z, state = jax.lax.while_loop(going_on, step, (z0, opt.init(z0)))
    return z, otu.tree_get(state, "count")


# Starting points keep every control this close (relative to its range) to its bounds or further:
# at a logit of -9.2 the sigmoid's slope is 1e-4, and beyond it the solver can no longer move.
BOUND_MARGIN = 1e-4
LOGIT_LIMIT = float(np.log(1 - BOUND_MARGIN) - np.log(BOUND_MARGIN))


def _logit(x: Array, lo: Array, hi: Array) -> Array:
    u = jnp.clip((x - lo) / (hi - lo), BOUND_MARGIN, 1 - BOUND_MARGIN)
    return jnp.log(u) - jnp.log1p(-u)


def tracking_guess(params: env.EnvParams, config: env.EnvConfig) -> Array:
    """Logits (H, 2) of the schedule that would put the fish on the reference every day: from
    w^d_t, the feeding level whose Euler step reaches w^d_{t+1} (within bounds), at the
    temperature nearest the model's optimum. The oracle starts from it."""
    g = params.growth
    t = jnp.arange(config.horizon)
    w, target = params.w_ref[t], params.w_ref[jnp.minimum(t + 1, params.w_ref.shape[0] - 1)]
    state = env.EnvState(w=w, t=t, feed=jnp.zeros_like(w))
    if config.system == "tank":
        T = jnp.clip(growth.optimal_temperature(g), params.temperatures[0], params.temperatures[-1]) * jnp.ones_like(w)
    else:
        T = env.exogenous_temperature(state, params)
    DO, UIA = env.water(state, params)
    gain_per_f, loss = growth.affine_rate(w, T, DO, UIA, g)
    f_lo, f_hi = params.feed_levels[0], params.feed_levels[-1]
    needed = target - w + params.step_days * loss
    safe = jnp.where(gain_per_f > 0, gain_per_f, 1.0)
    f = jnp.where(gain_per_f > 0, needed / (params.step_days * safe), f_lo)  # no growth possible: feed least
    z_f = _logit(jnp.clip(f, f_lo, f_hi), f_lo, f_hi)
    z_T = _logit(T, params.temperatures[0], params.temperatures[-1]) if config.system == "tank" else 0 * T
    return jnp.stack([z_f, z_T], axis=-1).astype(jnp.float32)


DEFAULT_SOLVER = SolverOptions()


def oracle(params: env.EnvParams, config: env.EnvConfig, options: SolverOptions = DEFAULT_SOLVER) -> Plan:
    """The open-loop schedule that maximises the undiscounted reward of the culture period."""
    _, start = env.reset(None, params)
    z0 = tracking_guess(params, config)
    z, iterations = minimise(lambda z: -plan_return(z, start, params, config), z0, options)

    def follow(memory, state):
        f, T = controls_from_logits(z[state.t], state, params, config)
        return memory, f, T

    rollout, _ = evaluate.control_rollout(follow, None, params, config)
    return Plan(rollout, jnp.sum(rollout.reward), iterations)


def mpc(
    params: env.EnvParams,
    config: env.EnvConfig,
    window: int,
    options: SolverOptions = DEFAULT_SOLVER,
    plant: env.EnvParams | None = None,
) -> Plan:
    """Model predictive control: re-plan ``window`` days every day from the measured weight.

    Args:
      params: the nominal model the planner optimises.
      config: the environment.
      window: days planned ahead (static; the culture period's remaining days when larger).
      options: stopping rule of each day's solve.
      plant: the system the plan is applied to (default: the nominal model itself).
    """
    plant = params if plant is None else plant
    z0 = jnp.zeros((window, 2), jnp.float32)

    def decide(memory, state):
        z_warm, total = memory
        z, iterations = minimise(lambda z: -plan_return(z, state, params, config), z_warm, options)
        f, T = controls_from_logits(z[0], state, params, config)
        # The warm start within LOGIT_LIMIT: a day pushed to a bound would stay there for good.
        shifted = jnp.clip(jnp.concatenate([z[1:], z[-1:]]), -LOGIT_LIMIT, LOGIT_LIMIT)
        return (shifted, total + iterations), f, T

    rollout, (_, iterations) = evaluate.control_rollout(decide, (z0, jnp.zeros((), jnp.int32)), plant, config)
    return Plan(rollout, jnp.sum(rollout.reward), iterations)
