"""Cage and tank systems as pure, gymnax-style environments.

One step is one decision (a day): the chosen feeding level (and, for tanks, the
water temperature) is held while the growth ODE advances ``step_days`` days.

- **cage**: action = index of a feeding level on ``feed_levels``; the
  temperature is exogenous (``forcing.T``).
- **tank**: action = ``i_feed * n_temp + i_temp``, the product grid of
  ``feed_levels`` and ``temperatures``.

DO and UIA come from the forcing profile for both. Observations are physical
(weight g, step, reference weight g); the state index is the job of
:mod:`aquajax.tabular.discretise`. ``reset(key, params)`` and
``step(key, state, action, params)`` batch with ``jax.vmap``.

**The episode end is the environment's** (:func:`episode_over`), and every consumer
(trainer, DP, gymnax wrapper, rollouts) takes it from :func:`step`:

- ``episode_end="fixed"`` (paper): the episode is the culture period; the step into
  its last day is terminal.
- ``episode_end="last_bins"`` (the authors' code): the episode terminates once the
  fish is harvested (:class:`Harvest`: the last weight bin of the learner's grid
  reached in its last time bin), and is truncated (not terminal: a learner
  bootstraps) at the ``max_steps`` cap.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from aquajax.sim import growth, rewards
from aquajax.sim.forcing import Forcing

Array = jax.Array

SYSTEMS = ("cage", "tank")
EPISODE_ENDS = ("fixed", "last_bins")
NEVER = 2**30  # a step (and weight bin) no episode reaches: the Harvest of a rule that never harvests


class EnvConfig(NamedTuple):
    """Static (shape- and branch-setting) settings of an environment; hashable."""

    system: str  # "cage" or "tank"
    n_feed: int  # number of feeding levels
    n_temp: int  # number of temperature levels (1 for cages)
    horizon: int  # steps in the culture period (days from first to last reference day)
    reward_timing: str = "current"  # rewards.TIMINGS: "current" (paper), "next", "previous" (authors' code)
    substeps: int = 1  # integrator sub-steps per decision
    integrator: str = "euler"  # "euler" or "rk4"
    episode_end: str = "fixed"  # EPISODE_ENDS: the culture period, or the authors' harvest rule
    max_steps: int = 0  # steps after which a "last_bins" episode is truncated; 0: the culture period

    @property
    def n_actions(self) -> int:
        return self.n_feed * self.n_temp

    @property
    def episode_steps(self) -> int:
        """Most steps an episode lasts: the culture period, or the ``last_bins`` cap."""
        return self.max_steps or self.horizon


def max_feed_actions(config: EnvConfig) -> Array:
    """(A,) bool: the actions that apply the largest feeding level (action = i_feed * n_temp + i_temp)."""
    return (jnp.arange(config.n_actions) // config.n_temp) == config.n_feed - 1


def with_episode_end(config: EnvConfig, episode_end: str, max_steps: int | None) -> EnvConfig:
    """``config`` whose episodes end as ``episode_end`` says (``max_steps``: the ``last_bins`` cap;
    None or ignored for ``fixed``: the culture period)."""
    return config._replace(episode_end=episode_end, max_steps=0 if episode_end == "fixed" else max_steps or 0)


class Harvest(NamedTuple):
    """When a ``last_bins`` episode terminates: once ``floor((w - w_min) / dw) >= w_bin`` at a
    step ``>= t_step`` (the last weight and time bin of a grid, :func:`aquajax.tabular.discretise.harvest`)."""

    w_min: Array  # (), g
    dw: Array  # (), g
    w_bin: Array  # (), float32, the weight bin index that harvests
    t_step: Array  # (), int32, first step of the harvest window


class EnvParams(NamedTuple):
    """Numeric settings of an environment (pytree; leaves may be batched)."""

    growth: growth.Coefficients
    forcing: Forcing  # per-step water conditions, (D,) each
    w_ref: Array  # (D,), reference weight at each step, g
    w0: Array  # (), stocking weight, g
    feed_levels: Array  # (n_feed,), relative feeding levels in (0, 1]
    temperatures: Array  # (n_temp,), tank temperatures, degC (ignored for cages)
    reward_weights: Array  # (4,), weights of e^2, |e|, f^2, |f| (rewards.WEIGHTS)
    lam: Array  # (), feed penalty of the reward
    step_days: Array  # (), days integrated per decision (paper 1; authors' code 7)
    harvest: Harvest  # the "last_bins" episode end (never harvests unless set, :func:`with_harvest`)
    series_start: Array  # (), int32, step of the first value of forcing and w_ref (0; see :func:`window`)


class EnvState(NamedTuple):
    w: Array  # (), weight, g
    t: Array  # (), int32, step index (0 = first reference day)
    feed: Array  # (), cumulative feed, g per fish


class Obs(NamedTuple):
    w: Array  # (), weight, g
    t: Array  # (), int32, step index
    w_ref: Array  # (), reference weight at step t, g


class StepInfo(NamedTuple):
    f: Array  # (), feeding level applied
    T: Array  # (), temperature applied, degC
    ration: Array  # (), feed given this step, g per fish
    error: Array  # (), relative tracking error that entered the reward
    terminated: Array  # (), bool, the episode ended by the MDP's rule (no bootstrap past it)


def check_config(config: EnvConfig) -> None:
    """Raise ValueError (one line) on an unusable static configuration."""
    if config.system not in SYSTEMS:
        raise ValueError(f"unknown system {config.system!r}; allowed: {list(SYSTEMS)}")
    if config.n_feed < 2:
        raise ValueError(f"feeding grid needs >= 2 levels, got n_feed={config.n_feed}")
    if config.system == "tank" and config.n_temp < 2:
        raise ValueError(f"tank temperature grid needs >= 2 levels, got n_temp={config.n_temp}")
    if config.system == "cage" and config.n_temp != 1:
        raise ValueError(f"cages have no temperature action: n_temp={config.n_temp} must be 1")
    if config.reward_timing not in rewards.TIMINGS:
        raise ValueError(
            f"unknown reward_timing {config.reward_timing!r}; allowed: {list(rewards.TIMINGS)}"
        )
    if config.integrator not in growth.INTEGRATORS:
        raise ValueError(
            f"unknown integrator {config.integrator!r}; allowed: {list(growth.INTEGRATORS)}"
        )
    if config.substeps < 1:
        raise ValueError(f"substeps={config.substeps} must be >= 1")
    if config.horizon < 1:
        raise ValueError(f"horizon={config.horizon} must be >= 1")
    if not (isinstance(config.max_steps, int) and config.max_steps >= 0):
        raise ValueError(f"max_steps={config.max_steps!r} must be an integer >= 0 (0: the culture period)")
    check_episode_end(config.episode_end, config.max_steps or config.horizon, config.horizon)


def check_episode_end(episode_end: str, max_steps: int, horizon: int, prefix: str = "",
                      unset: str = "") -> None:
    """The episode-end rule, for every consumer: a ``fixed`` episode lasts the culture period of
    ``horizon`` steps, a ``last_bins`` one at least that (its cap, ``max_steps``). One-line
    ValueError naming the keys as ``prefix`` + name (e.g. ``train.``); ``unset``: how the user
    leaves ``max_steps`` to the culture period, said in the error."""
    if episode_end not in EPISODE_ENDS:
        raise ValueError(f"unknown {prefix}episode_end {episode_end!r}; allowed: {list(EPISODE_ENDS)}")
    hint = f" ({unset}: the culture period)" if unset else ""
    if episode_end == "fixed" and max_steps != horizon:
        raise ValueError(f"{prefix}max_steps={max_steps} must equal the culture period ({horizon} steps) when "
                         f"{prefix}episode_end=fixed{hint}")
    if episode_end == "last_bins" and max_steps < horizon:
        raise ValueError(f"{prefix}max_steps={max_steps} must be >= the culture period ({horizon} steps) when "
                         f"{prefix}episode_end=last_bins")


def feed_grid(n: int, low: float = 0.01, high: float = 1.0) -> np.ndarray:
    """``n`` evenly spaced feeding levels in [low, high] within (0, 1]."""
    if n < 2:
        raise ValueError(f"feeding grid needs >= 2 levels, got {n}")
    if not 0 < low < high <= 1:
        raise ValueError(f"feeding levels must satisfy 0 < low < high <= 1, got [{low}, {high}]")
    return np.linspace(low, high, n, dtype=np.float32)


def temperature_grid(n: int, low: float, high: float, params: growth.Coefficients) -> np.ndarray:
    """``n`` evenly spaced tank temperatures in [low, high] within the valid range of ``params``'s model."""
    if n < 2:
        raise ValueError(f"temperature grid needs >= 2 levels, got {n}")
    if not low < high:
        raise ValueError(f"temperature grid needs low < high, got [{low}, {high}]")
    valid_low, valid_high = growth.temperature_range(params)
    if low < valid_low or high > valid_high:
        raise ValueError(
            f"temperature grid [{low}, {high}] C lies outside the growth preset's "
            f"{growth.temperature_range_text(params)}"
        )
    return np.linspace(low, high, n, dtype=np.float32)


def _at(x: Array, t: Array, start: Array) -> Array:
    """The value of series ``x`` (first value at step ``start``) at step t, clamped to its ends
    (steps past the end read the last value)."""
    return x[jnp.clip(t - start, 0, x.shape[-1] - 1)]


def window(params: EnvParams, t: Array, time_axis: int = -1) -> EnvParams:
    """``params`` with each per-step series (``forcing``, ``w_ref``) cut to its values at steps
    t - 1, t and t + 1 (clamped as :func:`step` clamps), the only ones a step from ``t`` reads,
    and ``series_start`` t - 1 (a scalar: map it with :func:`batch_axes`).

    A step from step ``t`` under the window is the step from ``t`` under ``params``; ``t`` is one
    step for all; ``time_axis`` is the series' time axis (it comes last in the window), so a batch
    can keep its series time-major, each step's values side by side (the trainer reads one
    contiguous slice per step instead of gathering each env's day).
    """
    def cut(x: Array) -> Array:
        at = lambda i: jax.lax.dynamic_index_in_dim(x, jnp.clip(i, 0, x.shape[time_axis] - 1), time_axis)  # noqa: E731
        return jnp.moveaxis(jnp.concatenate([at(t - 1), at(t), at(t + 1)], axis=time_axis), time_axis, -1)

    return params._replace(forcing=jax.tree_util.tree_map(cut, params.forcing), w_ref=cut(params.w_ref),
                           series_start=jnp.asarray(t - 1, jnp.int32))


def repeated(params, n: int):
    """``params`` (any pytree of arrays) with a leading axis of ``n`` systems on every leaf: a
    broadcast, the same values in each."""
    return jax.tree_util.tree_map(lambda x: jnp.broadcast_to(jnp.asarray(x), (n, *jnp.shape(x))), params)


def batch_axes(params: EnvParams, axis: int | None) -> EnvParams:
    """A ``vmap`` ``in_axes`` prefix for ``params``: ``axis`` for every leaf but the scalar
    ``series_start`` of a :func:`window`, which all share."""
    return jax.tree_util.tree_map(lambda _: axis, params)._replace(series_start=None)


def time_major(params: EnvParams) -> EnvParams:
    """``params`` with the time axis of each per-step series moved first (for :func:`window`)."""
    first = lambda x: jnp.moveaxis(x, -1, 0)  # noqa: E731
    return params._replace(forcing=jax.tree_util.tree_map(first, params.forcing), w_ref=first(params.w_ref))


def observe(state: EnvState, params: EnvParams) -> Obs:
    return Obs(w=state.w, t=state.t, w_ref=_at(params.w_ref, state.t, params.series_start))


def harvested(w: Array, t: Array, rule: Harvest) -> Array:
    """True where a fish of weight ``w`` (g) on step ``t`` is harvested by ``rule``."""
    return (t >= rule.t_step) & (jnp.floor((w - rule.w_min) / rule.dw) >= rule.w_bin)


def episode_over(w: Array, t: Array, params: EnvParams, config: EnvConfig) -> tuple[Array, Array]:
    """(terminated, truncated) after a step into weight ``w`` (g) on step ``t``.

    ``fixed``: terminated at the end of the culture period, never truncated. ``last_bins``:
    terminated once :func:`harvested`, else truncated at ``config.episode_steps``.
    """
    if config.episode_end == "fixed":
        return t >= config.horizon, jnp.zeros_like(t >= config.horizon)
    terminated = harvested(w, t, params.harvest)
    return terminated, ~terminated & (t >= config.episode_steps)


def reset(key: Array, params: EnvParams) -> tuple[Obs, EnvState]:
    """Stock a fish at ``w0`` on step 0. ``key`` is unused (deterministic start)."""
    del key
    w0 = jnp.asarray(params.w0, jnp.float32)
    state = EnvState(w=w0, t=jnp.zeros((), jnp.int32), feed=jnp.zeros((), jnp.float32))
    return observe(state, params), state


def controls(action: Array, state: EnvState, params: EnvParams, config: EnvConfig):
    """Feeding level and temperature (degC) that ``action`` applies in ``state``."""
    f = params.feed_levels[action // config.n_temp]
    if config.system == "tank":
        T = params.temperatures[action % config.n_temp]
    else:
        T = exogenous_temperature(state, params)
    return f, T


def step(
    key: Array, state: EnvState, action: Array, params: EnvParams, config: EnvConfig
) -> tuple[Obs, EnvState, Array, Array, StepInfo]:
    """Apply ``action`` for one decision step.

    Returns ``(obs, state, reward, done, info)``; ``done`` is True once the episode
    is over (:func:`episode_over`: terminated or truncated), ``info.terminated`` whether
    it was terminated.
    """
    del key
    f, T = controls(action, state, params, config)
    return apply_controls(state, f, T, params, config)


def apply_controls(
    state: EnvState, f: Array, T: Array, params: EnvParams, config: EnvConfig
) -> tuple[Obs, EnvState, Array, Array, StepInfo]:
    """One decision step with a continuous feeding level ``f`` and temperature ``T`` (degC).

    The step of :func:`step` for any control within bounds, not only grid
    actions (the baselines optimise it). Differentiable in ``f`` and ``T``.
    """
    DO, UIA = water(state, params)
    w_next = growth.integrate(
        state.w, f, T, DO, UIA, params.growth, params.step_days, config.substeps, config.integrator
    )
    ration = growth.daily_ration(state.w, f, params.growth) * params.step_days
    t_next = state.t + 1
    r, error = reward(state.w, w_next, state.t, f, params, config)
    new_state = EnvState(w=w_next, t=t_next, feed=state.feed + ration)
    terminated, truncated = episode_over(w_next, t_next, params, config)
    info = StepInfo(f=f, T=T, ration=ration, error=error, terminated=terminated)
    return observe(new_state, params), new_state, r, terminated | truncated, info


def reward(w: Array, w_next: Array, t: Array, f: Array, params: EnvParams, config: EnvConfig):
    """(reward, tracking error) of the step from weight ``w`` (g) on step ``t`` to ``w_next`` at
    feeding level ``f``, its error measured as ``config.reward_timing`` says."""
    start = params.series_start
    if config.reward_timing == "current":
        error = rewards.tracking_error(w, _at(params.w_ref, t, start))
    elif config.reward_timing == "previous":
        error = rewards.tracking_error(w, _at(params.w_ref, jnp.maximum(t - 1, 0), start))
    else:
        error = rewards.tracking_error(w_next, _at(params.w_ref, t + 1, start))
    return rewards.reward(params.reward_weights, error, f, params.lam), error


def water(state: EnvState, params: EnvParams) -> tuple[Array, Array]:
    """Dissolved oxygen and un-ionised ammonia (mg/l) of the forcing profile on the state's step."""
    start = params.series_start
    return _at(params.forcing.DO, state.t, start), _at(params.forcing.UIA, state.t, start)


def exogenous_temperature(state: EnvState, params: EnvParams) -> Array:
    """Water temperature of the forcing profile on the state's step, degC."""
    return _at(params.forcing.T, state.t, params.series_start)


def with_harvest(params: EnvParams, rule: Harvest) -> EnvParams:
    """``params`` whose ``last_bins`` episodes end by ``rule``, whose leaves (a scalar, or one
    value per run (R,)) are broadcast to the batch of ``params.w0`` ((R,) or (R, E))."""
    shape = jnp.shape(params.w0)

    def fit(x):
        x = jnp.asarray(x)
        return jnp.broadcast_to(x.reshape(x.shape + (1,) * (len(shape) - x.ndim)), shape)

    return params._replace(harvest=jax.tree_util.tree_map(fit, rule))


def make_params(
    growth_params: growth.Coefficients,
    w_ref: np.ndarray,
    forcing: Forcing,
    feed_levels: np.ndarray,
    temperatures: np.ndarray | None = None,
    reward: str = "l2",
    lam: float = 0.5,
    step_days: float = 1.0,
) -> EnvParams:
    """Validated :class:`EnvParams` (host side, before anything is jitted).

    Args:
      growth_params: growth coefficients (``growth.preset(...)``).
      w_ref: (D,) reference weight per step, g; ``w_ref[0]`` is the stocking weight.
      forcing: water conditions per step (at least one value).
      feed_levels: (n_feed,) feeding levels, each in (0, 1].
      temperatures: (n_temp,) tank temperatures within [Tmin, Tmax]; None for cages.
      reward: "l2", "l2_l1" or "l1".
      lam: feed penalty lambda >= 0.
      step_days: days integrated per decision, > 0.
    """
    w_ref = np.asarray(w_ref, np.float32)
    feed_levels = np.asarray(feed_levels, np.float32)
    if w_ref.ndim != 1 or len(w_ref) < 2 or np.any(~np.isfinite(w_ref)) or np.any(w_ref <= 0):
        raise ValueError("reference weights must be a 1-D array of >= 2 finite values > 0 g")
    if feed_levels.ndim != 1 or len(feed_levels) < 2:
        raise ValueError(f"feeding grid needs >= 2 levels, got shape {feed_levels.shape}")
    bad = feed_levels[(feed_levels <= 0) | (feed_levels > 1) | ~np.isfinite(feed_levels)]
    if bad.size:
        raise ValueError(f"feeding level {float(bad[0])} is outside the allowed range (0, 1]")
    if temperatures is None:
        temperatures = np.full(1, growth.optimal_temperature(growth_params), np.float32)
    temperatures = np.asarray(temperatures, np.float32)
    valid_low, valid_high = growth.temperature_range(growth_params)
    out = temperatures[(temperatures < valid_low) | (temperatures > valid_high)]
    if out.size:
        raise ValueError(
            f"temperature {float(out[0])} C is outside the growth preset's "
            f"{growth.temperature_range_text(growth_params)}"
        )
    if not (np.isfinite(lam) and lam >= 0):
        raise ValueError(f"reward lambda={lam} must be >= 0")
    if not (np.isfinite(step_days) and step_days > 0):
        raise ValueError(f"step_days={step_days} must be > 0")
    as32 = lambda x: jnp.asarray(x, jnp.float32)  # noqa: E731
    return EnvParams(
        growth=jax.tree_util.tree_map(as32, growth_params),
        forcing=jax.tree_util.tree_map(as32, forcing),
        w_ref=as32(w_ref),
        w0=as32(w_ref[0]),
        feed_levels=as32(feed_levels),
        temperatures=as32(temperatures),
        reward_weights=as32(rewards.weights(reward)),
        lam=as32(lam),
        step_days=as32(step_days),
        harvest=Harvest(w_min=as32(0.0), dw=as32(1.0), w_bin=as32(NEVER), t_step=jnp.int32(NEVER)),
        series_start=jnp.int32(0),
    )
