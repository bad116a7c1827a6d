import chex
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from aquajax.sim import env, forcing, growth, reference
from aquajax.tabular import discretise

P = growth.preset("thailand")
REF = reference.thailand()


def _cage(n_feed=6, timing="current", **kw):
    cfg = env.EnvConfig("cage", n_feed, 1, REF.n_steps, reward_timing=timing)
    params = env.make_params(P, REF.weight, forcing.constant(len(REF.weight)), env.feed_grid(n_feed), **kw)
    return cfg, params


def _tank(n_feed=5, n_temp=4):
    cfg = env.EnvConfig("tank", n_feed, n_temp, REF.n_steps)
    temps = env.temperature_grid(n_temp, 29.6, 30.7, P)
    params = env.make_params(P, REF.weight, forcing.constant(1), env.feed_grid(n_feed), temps)
    return cfg, params


def test_cage_step_by_hand():
    cfg, params = _cage()
    _, state = env.reset(jax.random.PRNGKey(0), params)
    assert float(state.w) == pytest.approx(REF.w0, rel=1e-6)
    a = jnp.int32(2)  # f = 0.01 + 2 * 0.198
    obs, state2, r, done, info = env.step(jax.random.PRNGKey(1), state, a, params, cfg)
    f = 0.01 + 2 * 0.99 / 5
    w1 = REF.w0 + float(growth.growth_rate(REF.w0, f, 29.7, 5.0, 0.0, P))
    assert float(info.f) == pytest.approx(f, rel=1e-6)
    assert float(state2.w) == pytest.approx(w1, rel=1e-5)
    assert int(state2.t) == 1 and not bool(done)
    # Paper timing: error at the state's weight = reference on day 1, so e = 0.
    assert float(r) == pytest.approx(-0.5 * f**2, rel=1e-5)
    assert float(info.ration) == pytest.approx(0.03 * f * REF.w0, rel=1e-5)
    assert float(obs.w_ref) == pytest.approx(REF.weight[1], rel=1e-6)


def test_reward_after_step_option():
    cfg, params = _cage(timing="next")
    _, state = env.reset(None, params)
    _, s2, r, _, info = env.step(None, state, jnp.int32(5), params, cfg)
    e = (float(s2.w) - REF.weight[1]) / REF.weight[1]
    assert float(r) == pytest.approx(-(e**2) - 0.5 * 1.0, rel=1e-5)


def test_reward_against_previous_day_option():
    cfg, params = _cage(timing="previous")
    _, state = env.reset(None, params)
    later = state._replace(w=jnp.float32(30.0), t=jnp.int32(10))
    _, _, r, _, info = env.step(None, later, jnp.int32(0), params, cfg)
    e = (30.0 - REF.weight[9]) / REF.weight[9]
    assert float(info.error) == pytest.approx(e, rel=1e-5)
    assert float(r) == pytest.approx(-(e**2) - 0.5 * 0.01**2, rel=1e-5)


def test_tank_action_grid_and_done():
    cfg, params = _tank()
    assert cfg.n_actions == 20
    _, state = env.reset(None, params)
    action = jnp.int32(3 * 4 + 1)
    f, T = env.controls(action, state, params, cfg)
    assert float(f) == pytest.approx(0.01 + 3 * 0.99 / 4, rel=1e-6)
    assert float(T) == pytest.approx(29.6 + 1.1 / 3, rel=1e-6)
    late = state._replace(t=jnp.int32(REF.n_steps - 1))
    *_, done, _ = env.step(None, late, action, params, cfg)
    assert bool(done)


def test_batched_reset_and_step_shapes():
    cfg, params = _tank()
    dims = chex.Dimensions(E=4096)
    keys = jax.random.split(jax.random.PRNGKey(0), dims.E)
    obs, state = jax.vmap(env.reset, in_axes=(0, None))(keys, params)
    chex.assert_shape([obs.w, obs.t, obs.w_ref, state.w, state.feed], dims["E"])
    actions = jax.random.randint(keys[0], dims["E"], 0, cfg.n_actions)
    step = jax.jit(jax.vmap(env.step, in_axes=(0, 0, 0, None, None)), static_argnums=4)
    obs, state, r, done, info = step(keys, state, actions, params, cfg)
    chex.assert_shape([obs.w, state.w, r, done, info.f, info.T, info.ration], dims["E"])
    chex.assert_type([r, state.w], jnp.float32)
    assert bool(jnp.all(jnp.isfinite(state.w)))


def test_batched_params_axis():
    """A batch of growth coefficients (e.g. disturbed cages) is one vmap."""
    cfg, params = _cage()
    rhos = jnp.linspace(0.8, 1.2, 8)
    batched = params._replace(growth=params.growth._replace(rho=rhos))
    axes = jax.tree_util.tree_map(lambda _: None, params)
    axes = axes._replace(growth=axes.growth._replace(rho=0))
    _, s = jax.vmap(env.reset, in_axes=(None, axes))(None, batched)
    _, s2, *_ = jax.vmap(env.step, in_axes=(None, 0, None, axes, None))(None, s, jnp.int32(3), batched, cfg)
    assert s2.w.shape == (8,)
    assert bool(jnp.all(jnp.diff(s2.w) > 0))  # longer days, faster growth


@pytest.mark.parametrize(
    "call, match",
    [
        (lambda: env.feed_grid(1), "needs >= 2 levels"),
        (lambda: env.feed_grid(5, 0.0, 1.0), r"0 < low < high <= 1"),
        (lambda: env.temperature_grid(4, 25.0, 30.0, P), "outside the growth preset"),
        (lambda: env.temperature_grid(1, 29.6, 30.7, P), "needs >= 2 levels"),
        (lambda: env.make_params(P, REF.weight, forcing.constant(1), np.array([0.5, 1.2])),
         r"feeding level 1.2\d* is outside the allowed range \(0, 1\]"),
        (lambda: env.make_params(P, REF.weight, forcing.constant(1), np.array([0.0, 0.5])),
         "feeding level 0.0 is outside"),
        (lambda: env.make_params(P, -REF.weight, forcing.constant(1), env.feed_grid(3)),
         "reference weights"),
        (lambda: env.check_config(env.EnvConfig("pond", 3, 1, 10)), "unknown system 'pond'"),
        (lambda: env.check_config(env.EnvConfig("tank", 3, 1, 10)), "n_temp=1"),
        (lambda: env.make_params(P, REF.weight, forcing.constant(1), env.feed_grid(3), reward="l3"),
         "unknown reward 'l3'"),
        (lambda: env.check_config(env.EnvConfig("cage", 3, 1, 10, reward_timing="later")),
         "unknown reward_timing"),
        (lambda: forcing.constant(10, DO=-1.0), "DO=-1.0"),
    ],
)
def test_bad_env_input(call, match):
    with pytest.raises(ValueError, match=match):
        call()


def test_discretise_bins():
    grid = discretise.make(10.0, 7, 6.24, 400.0, 335)
    assert grid.n_wbins == 41 and grid.n_tbins == 48 and grid.n_states == 41 * 48
    w = jnp.array([6.24, 16.23, 16.25, 2.0, 1e4])
    np.testing.assert_array_equal(discretise.weight_bin(w, grid), [0, 0, 1, 0, 40])
    t = jnp.array([0, 6, 7, 335, 500])
    np.testing.assert_array_equal(discretise.time_bin(t, grid), [0, 0, 1, 47, 47])
    s = discretise.state_index(jnp.float32(30.0), jnp.int32(15), grid)
    assert int(s) == 2 * 41 + 2
    harvest = discretise.harvest(grid)  # the last time and weight bin: step >= 329, w >= 406.24 g
    assert int(harvest.t_step) == 47 * 7 and float(harvest.w_bin) == 40
    assert bool(env.harvested(jnp.float32(420.0), jnp.int32(335), harvest))
    assert not bool(env.harvested(jnp.float32(390.0), jnp.int32(335), harvest))
    assert not bool(env.harvested(jnp.float32(420.0), jnp.int32(328), harvest))
    # exactly where the state index is the last state of the last time bin
    w = jnp.linspace(380.0, 430.0, 501)
    for t in (320, 329, 340):
        last = discretise.state_index(w, jnp.int32(t), grid) == grid.n_states - 1
        np.testing.assert_array_equal(env.harvested(w, jnp.int32(t), harvest), last)
    with pytest.raises(ValueError, match="dw=0"):
        discretise.make(0, 7, 6.24, 400.0, 335)
    with pytest.raises(ValueError, match="dt=2.5"):
        discretise.make(10, 2.5, 6.24, 400.0, 335)


@pytest.mark.parametrize("timing", ["current", "next", "previous"])
def test_a_step_under_the_window_is_the_step(timing):
    """env.window keeps what a step from t reads (t - 1, t, t + 1, clamped at both ends)."""
    cfg, params = _cage(timing=timing)
    n = len(REF.weight)
    series = forcing.Forcing(T=jnp.linspace(28.0, 31.0, n), DO=jnp.linspace(0.5, 6.0, n),
                             UIA=jnp.linspace(0.01, 0.5, n))
    params = params._replace(forcing=series)
    timed = env.time_major(params)
    chex.assert_shape(timed.w_ref, (n,))
    for t in (0, 1, 57, n - 2, n - 1, n + 3):
        state = env.EnvState(w=jnp.float32(30.0 + t), t=jnp.int32(t), feed=jnp.float32(0.0))
        _, want, r_want, _, info_want = env.step(None, state, jnp.int32(2), params, cfg)
        for window in (env.window(params, jnp.int32(t)), env.window(timed, jnp.int32(t), time_axis=0)):
            chex.assert_shape(window.w_ref, (3,))
            _, got, r_got, _, info_got = env.step(None, state, jnp.int32(2), window, cfg)
            assert float(got.w) == float(want.w) and float(r_got) == float(r_want), t
            assert int(got.t) == int(want.t) == t + 1
            assert float(info_got.error) == float(info_want.error) and float(info_got.T) == float(info_want.T)


def test_the_env_owns_the_episode_end():
    """fixed: terminated on the culture period's last step; last_bins: terminated at harvest,
    truncated (not terminated) at the max_steps cap."""
    cfg, params = _cage()
    grid = discretise.make(10.0, 7, float(params.w0), 400.0, cfg.horizon)
    step = lambda w, t, c, p: env.step(None, env.EnvState(jnp.float32(w), jnp.int32(t), jnp.float32(0)),  # noqa: E731
                                       jnp.int32(0), p, c)
    _, _, _, done, info = step(100.0, cfg.horizon - 2, cfg, params)
    assert not bool(done) and not bool(info.terminated)
    _, _, _, done, info = step(100.0, cfg.horizon - 1, cfg, params)
    assert bool(done) and bool(info.terminated)
    harvesting = cfg._replace(episode_end="last_bins", max_steps=cfg.horizon + 20)
    p = env.with_harvest(params, discretise.harvest(grid))
    _, _, _, done, info = step(100.0, cfg.horizon - 1, harvesting, p)  # culture period over, fish too small
    assert not bool(done) and not bool(info.terminated)
    _, _, _, done, info = step(450.0, cfg.horizon - 1, harvesting, p)  # harvested
    assert bool(done) and bool(info.terminated)
    _, _, _, done, info = step(100.0, cfg.horizon + 19, harvesting, p)  # the cap: truncated
    assert bool(done) and not bool(info.terminated)
    with pytest.raises(ValueError, match="unknown episode_end 'never'"):
        env.check_config(cfg._replace(episode_end="never"))
    with pytest.raises(ValueError, match="must be >= the culture period"):
        env.check_config(harvesting._replace(max_steps=10))
