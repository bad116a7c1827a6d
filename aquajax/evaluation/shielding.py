"""The shield: a table's action kept inside a band around the reference at the next weighing.

The actions allowed in a state are those whose level (and temperature), held until the next
weighing, bring the model's fish within ``band`` of the reference there. The table's own action
stands if allowed; else the allowed action it values most ("restricted"); if none is allowed, a
fallback policy's controls ("fallback"). ``aquajax-advise``, ``aquajax-farms`` and
``aquajax-robustness`` share :func:`controls`; :func:`rollout` is a shielded table acting every day
on the measured weight, predicting with the model it was given (not the plant's). A network's
controls are kept or replaced by the fallback's (:func:`held_or_fallback`).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from aquajax.evaluation import evaluate
from aquajax.sim import env
from aquajax.tabular import discretise

KINDS = (None, "restricted", "fallback")  # what :func:`controls`'s kind 0, 1, 2 means
BAND = 0.05  # the default band: relative distance to the reference allowed at the next weighing
FALLBACK = "dp_fine"  # the default fallback: the baseline whose controls stand where no action is allowed
EVERY = 7  # the default steps between the weighings a rollout's shield checks against (a week of days)


def _apply(state: env.EnvState, f, T, model: env.EnvParams, cfg: env.EnvConfig) -> env.EnvState:
    if cfg.system == "cage":  # the water, not the policy, sets a cage's temperature
        T = env.exogenous_temperature(state, model)
    return env.apply_controls(state, f, T, model, cfg)[1]


def predicted(state: env.EnvState, f, T, decide, model: env.EnvParams, cfg: env.EnvConfig, steps: int,
              n=None) -> jax.Array:
    """The model's weight (g) ``steps`` steps on: (f, T) today, then ``decide(state) -> (f, T)`` every
    step; with ``n`` (traced, 1 to ``steps``) only the first ``n`` steps are taken."""
    first = _apply(state, f, T, model, cfg)

    def day(s, i):
        f_s, T_s = decide(s)
        moved = _apply(s, f_s, T_s, model, cfg)
        return moved if n is None else jax.tree_util.tree_map(lambda a, b: jnp.where(i < n, a, b), moved, s), None

    return jax.lax.scan(day, first, jnp.arange(1, steps))[0].w


def held(f, T):
    """A rule that keeps the level ``f`` and temperature ``T`` (degC): a held action."""
    return lambda _: (f, T)


def controls(q_row: jax.Array, action: jax.Array, state: env.EnvState, fallback, model: env.EnvParams,
             cfg: env.EnvConfig, steps: int, n: jax.Array, target: jax.Array, band: float):
    """The shielded controls (pure; jittable): (f, T, kind, the action advised or -1).

    The actions allowed are those whose level (and temperature), held for ``n`` steps (at most
    the static ``steps``), bring the model's fish within ``band`` of ``target`` g. The table's
    ``action`` stands if allowed (kind 0); else the allowed action of the largest ``q_row`` (A,)
    value (1); if none is allowed, ``fallback(state) -> (f, T)`` (2, action -1)."""
    def outcome(a):
        f, T = env.controls(a, state, model, cfg)
        return predicted(state, f, T, held(f, T), model, cfg, steps, n)

    w_next = jax.vmap(outcome)(jnp.arange(cfg.n_actions, dtype=jnp.int32))
    inside = jnp.abs(w_next - target) <= band * target
    chosen = jnp.where(inside[action], action, jnp.argmax(jnp.where(inside, q_row, -jnp.inf))).astype(jnp.int32)
    f, T = env.controls(chosen, state, model, cfg)
    f_back, T_back = fallback(state)
    some = inside.any()
    kind = jnp.where(inside[action], 0, jnp.where(some, 1, 2))
    return jnp.where(some, f, f_back), jnp.where(some, T, T_back), kind, jnp.where(some, chosen, -1)


def held_or_fallback(f, T, state: env.EnvState, fallback, model: env.EnvParams, cfg: env.EnvConfig, steps: int,
                     n: jax.Array, target: jax.Array, band: float):
    """A policy's own controls inside the band (pure; jittable): (f, T, kind). ``(f, T)`` stand if,
    held for ``n`` steps (at most the static ``steps``), they bring the model's fish within ``band``
    of ``target`` g (kind 0); else ``fallback(state) -> (f, T)``'s (2). A network has no values to
    rank other actions by, so it has no "restricted" kind."""
    w_next = predicted(state, f, T, held(f, T), model, cfg, steps, n)
    inside = jnp.abs(w_next - target) <= band * target
    f_back, T_back = fallback(state)
    return jnp.where(inside, f, f_back), jnp.where(inside, T, T_back), jnp.where(inside, 0, 2)


def band_rule(rule, fallback, model: env.EnvParams, cfg: env.EnvConfig, every: int, band: float):
    """state -> (f, T, kind): ``rule(state) -> (f, T)``, a policy without values (a network), inside
    the band around the reference at the next weighing (every ``every`` steps), predicted with
    ``model``: :func:`held_or_fallback`."""
    def decide(state):
        n = steps_to_weighing(state.t, every, cfg.horizon)
        return held_or_fallback(*rule(state), state, fallback, model, cfg, every, n, model.w_ref[state.t + n], band)

    return decide


def steps_to_weighing(t: jax.Array, every: int, horizon: int) -> jax.Array:
    """Steps from step ``t`` to the next weighing, weighing every ``every`` steps from step 0 (at
    most to the end of the culture period)."""
    return jnp.minimum(every - t % every, horizon - t)


def rollout(q: jax.Array, actions: jax.Array, fallback, model: env.EnvParams, plant: env.EnvParams,
            cfg: env.EnvConfig, grid: discretise.Discretiser, band: float, every: int) -> evaluate.Rollout:
    """A shielded table on ``plant``: every step, in the state of the measured weight, the table's
    deployed action (``actions`` (S,), its values ``q`` (S, A)) inside :func:`controls`'s band
    around the reference at the next weighing (every ``every`` steps), predicted with ``model``."""
    def decide(memory, state):
        s = discretise.state_index(state.w, state.t, grid)
        n = steps_to_weighing(state.t, every, cfg.horizon)
        f, T, _, _ = controls(q[s], actions[s], state, fallback, model, cfg, every, n, model.w_ref[state.t + n], band)
        return memory, f, T

    return evaluate.control_rollout(decide, None, plant, cfg)[0]
