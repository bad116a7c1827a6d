"""Deep RL through rejax: the adapter steps as aquajax.sim.env does, maps continuous actions onto the
grid's bounds and clips them, observes the water and the weight's error, grows every
episode of a bank on one of its cages; tests/test_deeprun.py trains the agents."""

import sys

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from aquajax import config
from aquajax.learners.deep import deeprl
from aquajax.sim import env

SHORT = ["reference.last_day=57", "discretise.w_max=80"]


def _fish(overrides=(), **kwargs):
    setup = config.resolve(config.compose([*SHORT, *overrides]))
    return setup, deeprl.Fish(setup.static.env, setup.params.env, **kwargs)


@pytest.mark.slow  # 6 s: make test-all
def test_the_adapter_steps_as_the_env_does():
    setup, fish = _fish()
    params, cfg = setup.params.env, setup.static.env
    key = jax.random.PRNGKey(0)
    obs, state = fish.reset(key, fish.default_params)
    _, reference = env.reset(key, params)
    for i, action in enumerate(np.random.default_rng(0).integers(0, cfg.n_actions, 20)):
        obs, state, reward, done, info = fish.step(key, state, jnp.int32(action), fish.default_params)
        _, reference, r, d, _ = env.step(key, reference, jnp.int32(action), params, cfg)
        assert float(reward) == pytest.approx(float(r), rel=1e-6) and bool(done) == bool(d)
        assert float(state.w) == pytest.approx(float(reference.w), rel=1e-6) and int(state.t) == i + 1
        top = float(jnp.max(params.w_ref))
        np.testing.assert_allclose(obs, [reference.w / top, (i + 1) / cfg.horizon, params.w_ref[i + 1] / top],
                                   rtol=1e-6)
    assert fish.action_space(fish.default_params).n == cfg.n_actions
    assert fish.observation_space(fish.default_params).shape == (3,)


@pytest.mark.parametrize("unit_box", [True, False])
def test_a_continuous_action_outside_the_bounds_is_clipped_before_the_model(unit_box):
    setup, fish = _fish(["system=tank"], continuous=True, unit_box=unit_box)
    p = setup.params.env
    f, T = (p.feed_levels[0], p.feed_levels[-1]), (p.temperatures[0], p.temperatures[-1])
    middle = [(f[0] + f[1]) / 2, (T[0] + T[1]) / 2]
    asked_applied = [([5.0, 50.0], [f[1], T[1]]), ([-7.0, -5.0], [f[0], T[0]])]
    if unit_box:  # [-1, 1] per control, mapped onto the bounds
        asked_applied += [([0.0, 0.0], middle), ([-1.0, 1.0], [f[0], T[1]])]
    else:  # the controls' own units
        asked_applied += [(middle, middle)]
    _, state = fish.reset(None, fish.default_params)
    for asked, applied in asked_applied:
        _, moved, reward, _, info = fish.step(None, state, jnp.asarray(asked), fish.default_params)
        _, expected, r, _, _ = env.apply_controls(state, applied[0], applied[1], p, setup.static.env)
        assert float(info["f"]) == pytest.approx(float(applied[0]))
        assert float(info["T"]) == pytest.approx(float(applied[1]))
        assert float(moved.w) == pytest.approx(float(expected.w)) and float(reward) == pytest.approx(float(r))
    space = fish.action_space(fish.default_params)
    np.testing.assert_allclose(space.low, [-1.0, -1.0] if unit_box else [f[0], T[0]])
    np.testing.assert_allclose(space.high, [1.0, 1.0] if unit_box else [f[1], T[1]])


def test_the_water_and_the_error_join_the_observation():
    setup, fish = _fish(observation=deeprl.Observation(water=True, error=True))
    p = setup.params.env
    obs, state = fish.reset(None, fish.default_params)
    assert obs.shape == (7,) and fish.observation_space(fish.default_params).shape == (7,)
    assert 0.0 <= float(obs[5]) <= 1.0 and 0.0 <= float(obs[6]) <= 1.0  # sigma(DO), v(UIA)
    for w in (5.0, 9.0):
        seen = fish.observe_state(state._replace(w=jnp.float32(w)), p)
        assert float(seen[3]) == pytest.approx(w / float(p.w_ref[0]) - 1.0, rel=1e-6)  # the weight's error


def test_every_episode_of_a_bank_grows_on_one_of_its_cages():
    setup, _ = _fish()
    p, cfg = setup.params.env, setup.static.env
    bank = jax.tree_util.tree_map(lambda x: jnp.stack([x] * 4), p)  # four cages: stocking, h and water of their own
    offsets = jnp.asarray([-2.0, -1.0, 1.0, 2.0])
    bank = bank._replace(w0=jnp.asarray([4.0, 5.0, 6.0, 7.0]),
                         growth=bank.growth._replace(h=p.growth.h * (1 + offsets / 10)),
                         forcing=bank.forcing._replace(T=bank.forcing.T + offsets[:, None]))
    banked = deeprl.Fish(cfg, p, deeprl.Observation(water=True), bank=bank)
    params, keys = banked.default_params, jax.random.split(jax.random.PRNGKey(0), 12)
    obs, states = jax.jit(jax.vmap(banked.reset, in_axes=(0, None)))(keys, params)
    cages = jax.tree_util.tree_map(lambda x: x[states.cage], bank)  # each episode's cage
    np.testing.assert_allclose(states.fish.w, cages.w0, rtol=1e-6)  # stocked as its cage is
    np.testing.assert_allclose(obs, jax.vmap(banked.observe_state)(states.fish, cages), rtol=1e-6)
    action = jnp.int32(3)
    _, moved, reward, _, _ = jax.jit(jax.vmap(banked.step, in_axes=(0, 0, None, None)))(keys, states, action, params)
    _, expected, r, _, _ = jax.jit(jax.vmap(lambda k, s, c: env.step(k, s, action, c, cfg)))(keys, states.fish, cages)
    np.testing.assert_allclose(moved.fish.w, expected.w, rtol=1e-6)
    np.testing.assert_allclose(reward, r, rtol=1e-6)
    np.testing.assert_array_equal(moved.cage, states.cage)
    assert len(set(np.asarray(states.cage).tolist())) > 1  # the draws reach several cages


def test_wrong_agents_and_a_missing_extra_are_one_line_errors(monkeypatch):
    _, grid = _fish()
    _, box = _fish(continuous=True)
    for fish, name in ((box, "dqn"), (grid, "a2c")):
        with pytest.raises(ValueError, match=rf"learner='{name}' is not a deep RL agent; allowed: ppo"):
            deeprl.agent(name, fish, {})
    monkeypatch.setitem(sys.modules, "rejax", None)
    with pytest.raises(ValueError, match=r"pip install -e '\.\[deeprl\]'"):
        deeprl.agent("ppo", grid, {})
