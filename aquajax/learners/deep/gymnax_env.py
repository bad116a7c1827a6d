"""The cage and tank systems of :mod:`aquajax.sim.env` as gymnax environments (gymnax 1.0 API).

A deep-RL agent written against the gymnax 1.0 API (``reset`` / ``step`` with
auto-reset, ``action_space`` / ``observation_space``, the ``purerl`` wrappers)
trains on the same dynamics and reward as the tabular Q-learner, unchanged::

    import jax
    from aquajax.learners.deep.gymnax_env import make

    env, env_params = make(["system=tank"])          # any aquajax-train Hydra overrides
    keys = jax.random.split(jax.random.PRNGKey(0), 64)
    obs, state = jax.vmap(env.reset, in_axes=(0, None))(keys, env_params)        # obs (64, 3)
    actions = jax.vmap(env.action_space(env_params).sample)(keys)
    obs, state, reward, terminated, truncated, info = jax.vmap(
        env.step, in_axes=(0, 0, 0, None))(keys, state, actions, env_params)

Install the extra with ``pip install -e '.[gymnax]'``. ``import aquajax`` does
not import this module, so the core package works without gymnax.

Mapping onto the gymnax API:

- **action**: ``Discrete(n_actions)``; for cages the index of a feeding level,
  for tanks ``i_feed * n_temp + i_temp`` (as :func:`aquajax.sim.env.step`).
- **observation**: a float32 vector ``[w, t, w_ref]``: the fish's weight (g),
  the step (day) index since stocking (0 .. horizon) and the reference weight
  on that step (g). Unnormalised (weights of hundreds of grams, days up to the
  horizon); scale them in the agent if its network needs it.
- **reward**: that of :func:`aquajax.sim.env.step` (tracking error and feed penalty
  of the configured reward and timing).
- **episode end**: the environment's (:func:`aquajax.sim.env.episode_over`): with
  ``episode_end="fixed"`` the culture period (``EnvConfig.horizon`` steps) is a true
  terminal state (``terminated=True``, ``truncated=False``), as in the
  tabular trainer, which does not bootstrap past it; ``info["discount"]`` is 0 only
  at a terminal step. gymnax then auto-resets to
  the stocking weight on day 0; the pre-reset observation is in
  ``info["final_observation"]``.
- **state**: :class:`aquajax.sim.env.EnvState` (a NamedTuple pytree); **params**:
  :class:`aquajax.sim.env.EnvParams` (numeric, may be vmapped), while the
  :class:`aquajax.sim.env.EnvConfig` (system, grid sizes, horizon) is fixed per
  environment object.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import jax
import jax.numpy as jnp

from aquajax.sim import env

try:
    from gymnax.environments import environment as _gx_environment
    from gymnax.environments import spaces
except ImportError as error:  # pragma: no cover - exercised only without the extra
    raise ImportError(
        "aquajax.learners.deep.gymnax_env needs gymnax: pip install -e '.[gymnax]' (or pip install 'gymnax>=1.0,<1.1')"
    ) from error

Array = jax.Array

OBS_FIELDS = ("w", "t", "w_ref")  # order of the observation vector: weight g, step index, reference weight g


class FishGrowth(_gx_environment.Environment):
    """One aquajax system (cage or tank) as a gymnax environment.

    Args:
      config: the static settings (system, feeding/temperature grid sizes,
        horizon, reward timing, integrator).
      params: the default numeric parameters (``default_params``). If None they
        are resolved lazily, on first use, from the Hydra configuration with
        ``overrides`` (default ``["system=<config.system>"]``), which must give
        the same ``config``.
      overrides: Hydra overrides for the lazy default parameters.
    """

    _supports_transition_gradients = True  # the growth ODE is differentiable in the params

    def __init__(
        self,
        config: env.EnvConfig,
        params: env.EnvParams | None = None,
        overrides: Sequence[str] | None = None,
    ):
        super().__init__()
        env.check_config(config)
        self.config = config
        self._params = params
        self._overrides = tuple(overrides) if overrides is not None else (f"system={config.system}",)
        self.obs_shape = (len(OBS_FIELDS),)

    @property
    def default_params(self) -> env.EnvParams:
        if self._params is None:
            from aquajax import config as aqua_config

            setup = aqua_config.resolve(aqua_config.compose(self._overrides))
            if setup.static.env != self.config:
                raise ValueError(
                    f"overrides {list(self._overrides)} give {setup.static.env}, not this environment's "
                    f"{self.config}; pass params= (or use aquajax.learners.deep.gymnax_env.make)"
                )
            self._params = setup.params.env
        return self._params

    def step_env(
        self, key: Array, state: env.EnvState, action: int | Array, params: env.EnvParams
    ) -> tuple[Array, env.EnvState, Array, Array, dict[str, Any]]:
        """One decision (day) of :func:`aquajax.sim.env.step`, without auto-reset."""
        obs, state, reward, done, info = env.step(key, state, action, params, self.config)
        vector, state = self._apply_transition_gradient_policy(self._vector(obs), state)
        extra = {
            "f": info.f, "T": info.T, "ration": info.ration, "error": info.error,
            "discount": 1.0 - info.terminated.astype(jnp.float32),
        }
        return vector, state, reward, done, extra

    def reset_env(self, key: Array, params: env.EnvParams) -> tuple[Array, env.EnvState]:
        """Stock a fish at ``params.w0`` on day 0 (deterministic; ``key`` unused)."""
        obs, state = env.reset(key, params)
        return self._vector(obs), state

    @staticmethod
    def _vector(obs: env.Obs) -> Array:
        return jnp.stack([obs.w.astype(jnp.float32), obs.t.astype(jnp.float32), obs.w_ref.astype(jnp.float32)])

    def get_obs(self, state: env.EnvState, params: env.EnvParams | None = None, key: Array | None = None) -> Array:
        """Observation vector ``[w (g), t (step index), w_ref (g)]``, float32, shape (3,)."""
        params = self.default_params if params is None else params
        return self._vector(env.observe(state, params))

    def observe(self, key: Array, state: env.EnvState, action: Any, params: env.EnvParams) -> Array:
        del action
        return self.get_obs(state, params, key)

    def is_terminated(self, state: env.EnvState, params: env.EnvParams) -> Array:
        """The environment's terminal episode end (:func:`aquajax.sim.env.episode_over`)."""
        return env.episode_over(state.w, state.t, params, self.config)[0]

    def is_truncated(self, state: env.EnvState, params: env.EnvParams) -> Array:
        """The environment's truncation (the ``last_bins`` cap; never for ``fixed`` episodes)."""
        return env.episode_over(state.w, state.t, params, self.config)[1]

    @property
    def name(self) -> str:
        return f"aquajax-{self.config.system}"

    @property
    def num_actions(self) -> int:
        return self.config.n_actions

    def action_space(self, params: env.EnvParams | None = None) -> spaces.Discrete:
        """``Discrete(n_feed * n_temp)``."""
        return spaces.Discrete(self.config.n_actions)

    def observation_space(self, params: env.EnvParams) -> spaces.Box:
        """Box of ``[w, t, w_ref]``.

        Weight in [0, float32 max] g (the integrator keeps it >= ``w_floor`` > 0;
        no finite upper bound holds for every growth preset), step index in
        [0, horizon], reference weight between its smallest and largest value.
        """
        big = jnp.finfo(jnp.float32).max
        low = jnp.array([0.0, 0.0, jnp.min(params.w_ref)], jnp.float32)
        high = jnp.array([big, float(self.config.horizon), jnp.max(params.w_ref)], jnp.float32)
        return spaces.Box(low, high, self.obs_shape, jnp.float32)

    def state_space(self, params: env.EnvParams) -> spaces.Dict:
        """Weight (g), step index and cumulative feed (g per fish) of :class:`aquajax.sim.env.EnvState`."""
        big = jnp.finfo(jnp.float32).max
        return spaces.Dict(
            {
                "w": spaces.Box(0.0, big, (), jnp.float32),
                "t": spaces.Discrete(self.config.horizon + 1),
                "feed": spaces.Box(0.0, big, (), jnp.float32),
            }
        )


def make(overrides: Sequence[str] = ()) -> tuple[FishGrowth, env.EnvParams]:
    """``(env, env_params)`` of the setup ``aquajax-train`` would use with these Hydra overrides.

    E.g. ``make()`` (the default cage), ``make(["system=tank"])``,
    ``make(["experiment=paper_fig6_tank", "reference.last_day=60"])``. Only the
    system, growth, reference and reward settings matter; a ``grid`` is ignored
    (the params are those of a single run; batch them yourself and ``vmap``).
    """
    from aquajax import config as aqua_config

    setup = aqua_config.resolve(aqua_config.compose(list(overrides)))
    return FishGrowth(setup.static.env, setup.params.env, overrides), setup.params.env
