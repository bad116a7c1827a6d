"""Deep RL through rejax: the adapter steps as aquajax.env does, clips continuous actions to the
grid's bounds, and a tiny PPO and DQN train every seed in one call, the same twice."""

import sys

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from aquajax import config, deeprl, env, metrics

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


def test_a_continuous_action_outside_the_bounds_is_clipped_before_the_model():
    setup, fish = _fish(["system=tank"], continuous=True)
    p = setup.params.env
    _, state = fish.reset(None, fish.default_params)
    for asked, applied in (([5.0, 50.0], [p.feed_levels[-1], p.temperatures[-1]]),
                           ([-1.0, 0.0], [p.feed_levels[0], p.temperatures[0]])):
        _, moved, reward, _, info = fish.step(None, state, jnp.asarray(asked), fish.default_params)
        _, expected, r, _, _ = env.apply_controls(state, applied[0], applied[1], p, setup.static.env)
        assert float(info["f"]) == pytest.approx(float(applied[0]))
        assert float(info["T"]) == pytest.approx(float(applied[1]))
        assert float(moved.w) == pytest.approx(float(expected.w)) and float(reward) == pytest.approx(float(r))
    space = fish.action_space(fish.default_params)
    np.testing.assert_allclose(space.low, [p.feed_levels[0], p.temperatures[0]])


def test_the_water_joins_the_observation_as_the_model_weighs_it():
    setup, fish = _fish(observation=deeprl.Observation(water=True))
    obs, _ = fish.reset(None, fish.default_params)
    assert obs.shape == (6,) and fish.observation_space(fish.default_params).shape == (6,)
    assert 0.0 <= float(obs[4]) <= 1.0 and 0.0 <= float(obs[5]) <= 1.0  # sigma(DO), v(UIA)


def test_wrong_agents_and_a_missing_extra_are_one_line_errors(monkeypatch):
    _, grid = _fish()
    _, box = _fish(continuous=True)
    for fish, name, message in ((box, "dqn", "needs the discrete"), (grid, "a2c", "not a deep RL agent")):
        with pytest.raises(ValueError, match=message):
            deeprl.agent(name, fish, {})
    monkeypatch.setitem(sys.modules, "rejax", None)
    with pytest.raises(ValueError, match=r"pip install -e '\.\[deeprl\]'"):
        deeprl.agent("ppo", grid, {})


@pytest.mark.slow  # two agents compiled, about 40 s: make test-all
@pytest.mark.parametrize("name, settings", [
    ("ppo", dict(num_envs=8, num_steps=32, num_minibatches=4, num_epochs=2, normalize_rewards=True)),
    ("dqn", dict(num_envs=4, buffer_size=2048, fill_buffer=256, batch_size=32)),
])
def test_tiny_agents_train_every_seed_and_repeat_themselves(name, settings):
    setup, fish = _fish()
    agent = deeprl.agent(name, fish, dict(settings, total_timesteps=2048, eval_freq=2048,
                                          skip_initial_evaluation=True, gamma=0.99))
    first, again = deeprl.train(agent, seeds=2, seed=3), deeprl.train(agent, seeds=2, seed=3)
    # rejax builds a new train-state class per call: compare the leaves
    leaves, repeated = jax.tree_util.tree_leaves(first), jax.tree_util.tree_leaves(again)
    assert len(leaves) == len(repeated) and all(np.array_equal(a, b) for a, b in zip(leaves, repeated, strict=True))
    rollouts = deeprl.rollouts(agent, first, fish, setup.params.env)
    assert rollouts.w.shape == (2, setup.static.env.horizon + 1)
    scores = metrics.summary(rollouts.w, rollouts.w_ref, rollouts.ration)
    assert np.all(np.isfinite(np.asarray(scores["mape"])))
