"""The gymnax view of the cage and tank environments (aquajax.learners.deep.gymnax_env)."""

import subprocess
import sys

import pytest

pytest.importorskip("gymnax")

import chex  # noqa: E402
import jax  # noqa: E402
import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402
from gymnax.environments import spaces  # noqa: E402
from gymnax.wrappers.purerl import LogWrapper  # noqa: E402

from aquajax.learners.deep.gymnax_env import FishGrowth, make
from aquajax.sim import env as aenv

B = 64  # envs stepped together


def _reference_vector(obs: aenv.Obs) -> np.ndarray:
    return np.stack([np.asarray(obs.w), np.asarray(obs.t, np.float32), np.asarray(obs.w_ref)], axis=-1)


def _rollout(env, params, n_steps, seed=0):
    """Step B gymnax envs and B aquajax envs (reset by hand at done) with the same random actions."""
    g_reset = jax.jit(jax.vmap(env.reset, in_axes=(0, None)))
    g_step = jax.jit(jax.vmap(env.step, in_axes=(0, 0, 0, None)))
    a_step = jax.jit(jax.vmap(lambda k, s, a, p: aenv.step(k, s, a, p, env.config), in_axes=(0, 0, 0, None)))
    a_reset = jax.vmap(aenv.reset, in_axes=(0, None))
    key = jax.random.PRNGKey(seed)
    key, k0 = jax.random.split(key)
    keys = jax.random.split(k0, B)
    g_obs, g_state = g_reset(keys, params)
    a_obs, a_state = a_reset(keys, params)
    np.testing.assert_array_equal(np.asarray(g_obs), _reference_vector(a_obs))
    space = env.action_space(params)
    steps = []
    for _ in range(n_steps):
        key, ka, ks = jax.random.split(key, 3)
        actions = jax.vmap(space.sample)(jax.random.split(ka, B))
        keys = jax.random.split(ks, B)
        g_obs, g_state, g_r, term, trunc, info = g_step(keys, g_state, actions, params)
        a_obs, a_next, a_r, a_done, a_info = a_step(keys, a_state, actions, params)
        steps.append((g_obs, g_state, g_r, term, trunc, info, a_obs, a_next, a_r, a_done, a_info))
        # the reference resets by hand where the episode is over (gymnax auto-resets)
        _, fresh = a_reset(keys, params)
        a_state = jax.tree_util.tree_map(lambda x, y, d=a_done: jnp.where(d, x, y), fresh, a_next)
    return steps


@pytest.fixture(scope="module")
def cage():
    return make([])


@pytest.fixture(scope="module")
def tank():
    return make(["system=tank"])


@pytest.fixture(scope="module", params=["cage", "tank"])
def short(request):
    """Culture period of 10 steps (days 1..11)."""
    return make([f"system={request.param}", "reference.last_day=11"])


@pytest.mark.parametrize("system", ["cage", "tank"])
def test_batched_steps_match_aquajax_env(system, cage, tank):
    env, params = cage if system == "cage" else tank
    assert env.config.system == system and env.config.horizon > 40
    for g_obs, g_state, g_r, term, trunc, info, a_obs, a_next, a_r, a_done, a_info in _rollout(env, params, 40):
        np.testing.assert_array_equal(np.asarray(g_obs), _reference_vector(a_obs))
        np.testing.assert_array_equal(np.asarray(g_r), np.asarray(a_r))
        np.testing.assert_array_equal(np.asarray(term), np.asarray(a_done))
        assert not np.any(np.asarray(trunc))
        for leaf_g, leaf_a in zip(jax.tree_util.tree_leaves(g_state), jax.tree_util.tree_leaves(a_next), strict=True):
            np.testing.assert_array_equal(np.asarray(leaf_g), np.asarray(leaf_a))
        np.testing.assert_array_equal(np.asarray(info["f"]), np.asarray(a_info.f))
        np.testing.assert_array_equal(np.asarray(info["T"]), np.asarray(a_info.T))
    assert not np.any(np.asarray(term))  # 40 steps are inside the culture period


@pytest.mark.parametrize("system", ["cage", "tank"])
def test_spaces(system, cage, tank):
    env, params = cage if system == "cage" else tank
    a_space, o_space = env.action_space(params), env.observation_space(params)
    assert isinstance(a_space, spaces.Discrete) and isinstance(o_space, spaces.Box)
    assert a_space.n == env.num_actions == env.config.n_actions == env.config.n_feed * env.config.n_temp
    assert env.name == f"aquajax-{system}"
    assert o_space.shape == (3,) and o_space.dtype == jnp.float32
    assert float(o_space.high[1]) == env.config.horizon
    actions = jax.vmap(a_space.sample)(jax.random.split(jax.random.PRNGKey(1), 256))
    assert bool(jnp.all(jax.vmap(a_space.contains)(actions)))
    assert int(actions.max()) < env.num_actions
    chex.assert_shape(o_space.sample(jax.random.PRNGKey(2)), (3,))

    obs0, state0 = env.reset(jax.random.PRNGKey(0), params)
    chex.assert_shape(obs0, (3,))
    chex.assert_type(obs0, jnp.float32)
    assert bool(o_space.contains(obs0)) and bool(env.state_space(params).contains(state0))
    np.testing.assert_array_equal(np.asarray(env.get_obs(state0, params)), np.asarray(obs0))
    for g_obs, g_state, _, term, trunc, info, *_ in _rollout(env, params, 5, seed=3):
        chex.assert_shape([g_obs, info["final_observation"]], (B, 3))
        chex.assert_type([g_obs, info["final_observation"]], jnp.float32)
        chex.assert_shape([term, trunc, info["discount"]], (B,))
        chex.assert_type(term, bool)
        assert bool(jnp.all(jax.vmap(o_space.contains)(g_obs)))
        assert bool(jnp.all(jax.vmap(env.state_space(params).contains)(g_state)))


def test_auto_reset_at_end_of_culture_period(short):
    env, params = short
    assert env.config.horizon == 10
    w0 = float(params.w0)
    steps = _rollout(env, params, 25, seed=4)
    o_space = env.observation_space(params)
    for i, (g_obs, g_state, g_r, term, trunc, info, a_obs, _, a_r, a_done, _) in enumerate(steps):
        end = (i + 1) % 10 == 0  # steps 10 and 20 end an episode
        assert bool(np.all(np.asarray(term) == end)) and not np.any(np.asarray(trunc))
        np.testing.assert_array_equal(np.asarray(g_r), np.asarray(a_r))
        np.testing.assert_array_equal(np.asarray(term), np.asarray(a_done))
        # the pre-reset observation is the aquajax one, inside the observation space
        np.testing.assert_array_equal(np.asarray(info["final_observation"]), _reference_vector(a_obs))
        assert bool(jnp.all(jax.vmap(o_space.contains)(info["final_observation"])))
        if end:
            np.testing.assert_array_equal(np.asarray(info["final_observation"])[:, 1], 10.0)
            np.testing.assert_array_equal(np.asarray(g_obs), np.tile([w0, 0.0, float(params.w_ref[0])], (B, 1)))
            np.testing.assert_array_equal(np.asarray(g_state.w), w0)
            np.testing.assert_array_equal(np.asarray(g_state.t), 0)
            np.testing.assert_array_equal(np.asarray(g_state.feed), 0.0)
            np.testing.assert_array_equal(np.asarray(info["discount"]), 0.0)
        else:
            np.testing.assert_array_equal(np.asarray(g_obs), _reference_vector(a_obs))
            np.testing.assert_array_equal(np.asarray(g_state.t), (i + 1) % 10)


def test_log_wrapper_counts_episodes(short):
    """A purerl-style agent's LogWrapper sees episodes of the culture period's length."""
    env, params = short
    wrapped = LogWrapper(env)
    keys = jax.random.split(jax.random.PRNGKey(5), 8)
    _, state = jax.vmap(wrapped.reset, in_axes=(0, None))(keys, params)
    step = jax.jit(jax.vmap(wrapped.step, in_axes=(0, 0, 0, None)))
    total = jnp.zeros(8)
    for i in range(10):
        actions = jnp.full((8,), i % env.num_actions, jnp.int32)
        _, state, r, _, _, info = step(keys, state, actions, params)
        total = total + r
    assert bool(jnp.all(info["returned_episode"]))
    np.testing.assert_array_equal(np.asarray(info["returned_episode_lengths"]), 10)
    np.testing.assert_allclose(np.asarray(info["returned_episode_returns"]), np.asarray(total), rtol=1e-6)


def test_default_params_resolved_lazily(cage):
    env, params = cage
    lazy = FishGrowth(env.config)
    assert lazy._params is None
    for x, y in zip(jax.tree_util.tree_leaves(lazy.default_params), jax.tree_util.tree_leaves(params), strict=True):
        np.testing.assert_array_equal(np.asarray(x), np.asarray(y))
    obs, _ = lazy.reset(jax.random.PRNGKey(0))  # params=None -> default_params
    assert float(obs[0]) == float(params.w0)
    mismatched = FishGrowth(env.config._replace(n_feed=3))
    with pytest.raises(ValueError, match="pass params="):
        _ = mismatched.default_params


@pytest.mark.e2e
def test_aquajax_imports_without_gymnax():
    code = (
        "import sys; sys.modules['gymnax'] = None\n"
        "import aquajax\n"
        "try:\n"
        "    import aquajax.learners.deep.gymnax_env\n"
        "except ImportError as e:\n"
        "    assert \"pip install -e '.[gymnax]'\" in str(e), e\n"
        "else:\n"
        "    raise SystemExit('gymnax_env imported without gymnax')\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True, timeout=120)
