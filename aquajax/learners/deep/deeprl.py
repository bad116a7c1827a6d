"""Deep RL on the same fish: rejax's PPO on aquajax's cage and tank systems.

    from aquajax import config, deeprl
    setup = config.resolve(config.compose([]))                 # any aquajax-train overrides
    fish = deeprl.Fish(setup.static.env, setup.params.env, deeprl.Observation(), continuous=False)
    agent = deeprl.agent("ppo", fish, {"total_timesteps": 200_000})
    states = jax.jit(jax.vmap(lambda k: agent.train(k)[0]))(jax.random.split(jax.random.PRNGKey(0), 2))
    policies = deeprl.policies(agent, states)                 # what acting needs, a leading seed axis
    rollouts = deeprl.rollouts(agent, policies, fish, setup.params.env)   # the deterministic policy's

`rejax <https://github.com/keraJLi/rejax>`_ trains gymnax environments in pure JAX. It reads the
pre-1.0 gymnax step (``obs, state, reward, done, info``: five values, one ``done``) and
``env_params.max_steps_in_episode``; :class:`Fish` gives it both, on :func:`aquajax.sim.env.step`'s
dynamics and reward, with observations a network can read (:class:`Observation`: scaled to about
[0, 1]) and either the learner's action grid (``Discrete``) or a continuous feeding level (and
tank temperature) within the grid's bounds (``Box``: by default [-1, 1] per control, mapped onto
the bounds, else the bounds themselves; an action outside is clipped before the model sees it).
With a bank of disturbed cages (:class:`FishParams`, ``bank``) every episode starts
on one of them, drawn at random, which is what training under disturbance is. ``aquajax-train
learner=ppo`` trains the agent on a run's setup (:mod:`aquajax.experiment.deeprun`). Install the
extra with ``pip install -e '.[deeprl]'``.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import jax
import jax.numpy as jnp

from aquajax.config.deep import import_rejax
from aquajax.evaluation import evaluate
from aquajax.sim import env, growth

try:
    from flax import struct
    from gymnax.environments import spaces

    from aquajax.learners.deep import gymnax_env
except ImportError as error:  # pragma: no cover - exercised only without the extra
    raise ImportError("aquajax.learners.deep.deeprl needs rejax: pip install -e '.[deeprl]'") from error

Array = jax.Array
AGENTS = ("ppo",)  # rejax's agents offered (DQN and SAC were withdrawn: aquajax.learners.RETIRED)


class Observation(NamedTuple):
    """What the agent sees each day (a static choice of the run), besides ``[w, t, w_ref]`` scaled."""

    water: bool = False  # add the day's water, as the model weighs it: (T - Topt) / (Tmax - Tmin), sigma(DO), v(UIA)
    error: bool = False  # add the weighed weight's relative error (w - w_ref) / w_ref (the fish are weighed daily)

    @property
    def size(self) -> int:
        return 3 + 3 * self.water + self.error


@struct.dataclass
class FishParams:
    """rejax's ``env_params``: aquajax's parameters, the disturbed cages episodes start on (None:
    every episode on ``env``) and the episode's length."""

    env: env.EnvParams
    bank: env.EnvParams | None = None  # leaves (cages, ...): each episode's system, drawn at reset
    max_steps_in_episode: int = struct.field(pytree_node=False, default=0)


@struct.dataclass
class Cage:
    """The state of an episode on a bank's cage: the fish's and which cage they grow in."""

    fish: env.EnvState
    cage: Array  # (), int32, index into FishParams.bank


class Fish(gymnax_env.FishGrowth):
    """One aquajax system as a gymnax environment of the five-value step rejax calls (the
    gymnax 1.0 one of :class:`aquajax.learners.deep.gymnax_env.FishGrowth` returns six).

    The observation is ``[w / w_top, t / horizon, w_ref / w_top]`` (``w_top`` the run's
    reference's largest weight, fixed at construction), with :class:`Observation`'s additions. Episodes end as the env's
    (:func:`aquajax.sim.env.episode_over`) and auto-reset to stocking. With ``FishParams.bank``
    the state is a :class:`Cage` and every episode grows on a cage of the bank, drawn at reset.
    A continuous action is ``[f]`` (``[f, T]`` for tanks) in [-1, 1] per control, mapped onto the
    grid's bounds (``unit_box``: a Gaussian policy's initial spread then fits every control's range),
    or in the controls' own units."""

    def __init__(self, config: env.EnvConfig, params: env.EnvParams, observation: Observation | None = None,
                 continuous: bool = False, bank: env.EnvParams | None = None, unit_box: bool = True):
        super().__init__(config, params)
        self.continuous = continuous
        self.unit_box = unit_box
        self.observation = Observation() if observation is None else observation
        self._params = FishParams(env=params, bank=bank, max_steps_in_episode=config.episode_steps)
        self.w_top = float(jnp.max(params.w_ref))  # the weights' scale: the run's largest reference weight, g

    @property
    def default_params(self) -> FishParams:
        """rejax's ``env_params``: the run's parameters (unbatched), its bank and the culture period."""
        return self._params

    @staticmethod
    def system(state, params: FishParams) -> tuple[env.EnvState, env.EnvParams]:
        """(the fish's state, the system they grow in) of an episode's ``state``."""
        if params.bank is None:
            return state, params.env
        return state.fish, jax.tree_util.tree_map(lambda x: x[state.cage], params.bank)

    def observe_state(self, state: env.EnvState, params: env.EnvParams) -> Array:
        """The observation vector (float32) of ``state`` in the system ``params``."""
        top = self.w_top
        t = jnp.minimum(state.t, params.w_ref.shape[-1] - 1)
        parts = [state.w / top, state.t / self.config.horizon, params.w_ref[t] / top]
        if self.observation.error:
            parts.append(state.w / params.w_ref[t] - 1.0)
        if self.observation.water:
            g = params.growth
            T = env.exogenous_temperature(state, params)
            DO, UIA = env.water(state, params)
            low, high = growth.model_of(g).temperature_range(g)
            parts += [(T - growth.optimal_temperature(g)) / (high - low), *growth.dissolved_factors(DO, UIA, g)]
        return jnp.stack([jnp.asarray(x, jnp.float32) for x in parts])

    def controls(self, action: Array, state: env.EnvState, params: env.EnvParams) -> tuple[Array, Array]:
        """(feeding level, temperature degC) of ``action``: a grid index, or a continuous
        ``[f]`` (``[f, T]`` for tanks) mapped onto the grid's bounds and clipped to them."""
        if not self.continuous:
            return env.controls(action, state, params, self.config)
        action = jnp.atleast_1d(action)
        f = self._within(action[0], params.feed_levels[0], params.feed_levels[-1])
        if self.config.system == "tank":
            return f, self._within(action[1], params.temperatures[0], params.temperatures[-1])
        return f, env.exogenous_temperature(state, params)

    def _within(self, a: Array, low: Array, high: Array) -> Array:
        """A continuous action's control in [low, high]: clipped, after mapping [-1, 1] onto it (unit box)."""
        if self.unit_box:
            return low + (jnp.clip(a, -1.0, 1.0) + 1.0) * 0.5 * (high - low)
        return jnp.clip(a, low, high)

    def step_env(self, key: Array, state, action: Array, params: FishParams):
        fish, system = self.system(state, params)
        f, T = self.controls(action, fish, system)
        _, nxt, reward, done, info = env.apply_controls(fish, f, T, system, self.config)
        extra = {"f": info.f, "T": info.T, "ration": info.ration, "error": info.error}
        nxt_state = nxt if params.bank is None else Cage(fish=nxt, cage=state.cage)
        return self.observe_state(nxt, system), nxt_state, reward, done, extra

    def reset_env(self, key: Array, params: FishParams):
        if params.bank is None:
            _, state = env.reset(key, params.env)
            return self.observe_state(state, params.env), state
        cage = jax.random.randint(key, (), 0, jax.tree_util.tree_leaves(params.bank)[0].shape[0])
        system = jax.tree_util.tree_map(lambda x: x[cage], params.bank)
        fish = env.reset(key, system)[1]
        return self.observe_state(fish, system), Cage(fish=fish, cage=cage)

    def step(self, key: Array, state: env.EnvState, action: Array, params: FishParams):
        """``(obs, state, reward, done, info)``, reset to stocking where ``done``."""
        obs, nxt, reward, done, info = self.step_env(key, state, action, params)
        obs_reset, reset = self.reset_env(key, params)
        nxt = jax.tree_util.tree_map(lambda a, b: jnp.where(done, a, b), reset, nxt)
        return jnp.where(done, obs_reset, obs), nxt, reward, done, info

    def reset(self, key: Array, params: FishParams):
        return self.reset_env(key, params)

    def get_obs(self, state, params: FishParams | None = None, key: Array | None = None) -> Array:
        return self.observe_state(*self.system(state, self.default_params if params is None else params))

    def is_terminated(self, state, params: FishParams) -> Array:
        return super().is_terminated(*self.system(state, params))

    def is_truncated(self, state, params: FishParams) -> Array:
        return super().is_truncated(*self.system(state, params))

    def action_space(self, params: FishParams | None = None):
        """The grid's ``Discrete(n_actions)``, or a ``Box`` of the feeding level (and tank temperature):
        [-1, 1] per control with ``unit_box``, else the grid's bounds."""
        if not self.continuous:
            return spaces.Discrete(self.config.n_actions)
        if params is None:
            raise ValueError("a continuous action space needs the params (its bounds)")
        p = params.env
        if self.unit_box:
            n = 2 if self.config.system == "tank" else 1
            return spaces.Box(-jnp.ones(n, jnp.float32), jnp.ones(n, jnp.float32), (n,), jnp.float32)
        low, high = [p.feed_levels[0]], [p.feed_levels[-1]]
        if self.config.system == "tank":
            low, high = low + [p.temperatures[0]], high + [p.temperatures[-1]]
        return spaces.Box(jnp.asarray(low, jnp.float32), jnp.asarray(high, jnp.float32), (len(low),), jnp.float32)

    def observation_space(self, params: FishParams):
        return spaces.Box(-jnp.inf, jnp.inf, (self.observation.size,), jnp.float32)


def agent(name: str, fish: Fish, settings: dict[str, Any]):
    """rejax's agent ``name`` (:data:`AGENTS`) on ``fish`` with ``settings`` (rejax's keywords)."""
    if name not in AGENTS:
        raise ValueError(f"learner={name!r} is not a deep RL agent; allowed: {', '.join(AGENTS)}")
    return import_rejax().get_algo(name).create(env=fish, env_params=fish.default_params, **settings)


def policy_of(algo, ts) -> dict:
    """What acting needs of a train state ``ts``: the actor's parameters and the observation
    normaliser's statistics where the agent has one."""
    out = {"params": ts.actor_ts.params}
    if getattr(algo, "normalize_observations", False):
        out["obs_rms"] = ts.obs_rms_state
    return out


def policies(algo, states) -> dict:
    """:func:`policy_of` train states with a leading seed axis (leaves keep it)."""
    return jax.vmap(lambda ts: policy_of(algo, ts))(states)


def deterministic_act(algo, policy: dict):
    """obs -> the agent's action without sampling (``policy`` from :func:`policy_of`): the actor's
    most probable grid action, or its Gaussian's mean."""
    def mode(module, obs):
        return module._action_dist(obs).mode()

    def act(obs):
        if "obs_rms" in policy:
            obs = algo.normalize_obs(policy["obs_rms"], obs)
        return algo.actor.apply(policy["params"], obs[None], method=mode)[0]

    return act


def controls_rule(algo, policy: dict, fish: Fish, params: env.EnvParams):
    """state -> (f, T): one policy (:func:`policy_of`) acting deterministically on ``state`` as
    observed in the system ``params`` (its reference and, if observed, its water)."""
    act = deterministic_act(algo, policy)
    return lambda state: fish.controls(act(fish.observe_state(state, params)), state, params)


def rollout(algo, policy: dict, fish: Fish, params: env.EnvParams) -> evaluate.Rollout:
    """One policy (:func:`policy_of`) acting deterministically over the culture period on the
    system ``params`` (the weight and, if observed, the water of that system)."""
    rule = controls_rule(algo, policy, fish, params)

    def decide(memory, state):
        return memory, *rule(state)

    return evaluate.control_rollout(decide, None, params, fish.config)[0]


def rollouts(algo, policies: dict, fish: Fish, params: env.EnvParams) -> evaluate.Rollout:
    """Each seed's deterministic policy (:func:`policies`) over the culture period on ``params``
    (:class:`aquajax.evaluation.evaluate.Rollout`, leaves with a leading seed axis)."""
    return jax.jit(jax.vmap(lambda p: rollout(algo, p, fish, params)))(policies)
