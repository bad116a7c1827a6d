"""Baselines: the oracle against scipy and a hand-derived case, MPC = oracle, DP optimality,
the farm table's mapping, and the ordering every baseline must respect."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from scipy.optimize import minimize

from aquajax import config
from aquajax.baselines import control, dp, farm, suite
from aquajax.evaluation import evaluate, metrics
from aquajax.sim import env, forcing, growth, reference
from aquajax.tabular import discretise, qlearning

P = growth.preset("thailand")
SHORT = reference.thailand(1, 31)  # 30 decision days
EXACT = control.SolverOptions(500, 1e-6, 3)


def _cage(w_ref=SHORT.weight, lam=0.1, timing="next", n_feed=6):
    cfg = env.EnvConfig("cage", n_feed, 1, len(w_ref) - 1, reward_timing=timing)
    params = env.make_params(P, w_ref, forcing.constant(len(w_ref)), env.feed_grid(n_feed), lam=lam)
    return params, cfg


def _numpy_return(f, w_ref, lam):
    """Undiscounted L2 reward (error after the step) of schedule ``f`` under a daily Euler step, float64."""
    p = P
    tau = np.exp(-p.kappa * ((p.Topt - 29.7) / (p.Topt - p.Tmin)) ** 4)  # T = 29.7 = Topt: tau = 1
    k = p.kmin * np.exp(p.j * (29.7 - p.Tmin))
    w, total = float(w_ref[0]), 0.0
    for t, f_t in enumerate(f):
        w = w + p.h * p.rho * f_t * p.b * (1 - p.a) * tau * w**p.m - k * w**p.n
        e = (w - w_ref[t + 1]) / w_ref[t + 1]
        total -= e**2 + lam * f_t**2
    return total


@pytest.mark.parametrize("timing", ["next", pytest.param("current", marks=pytest.mark.slow),
                                    pytest.param("previous", marks=pytest.mark.slow)])  # 7 s each
def test_plan_gradient_is_the_autodiff_gradient(timing):
    """The adjoint gradient of a plan's reward, in the logits and the start weight, equals reverse-mode
    autodiff through the day-by-day scan, for every reward timing and for a window past the horizon."""
    params, cfg = _cage(timing=timing)
    z = 0.5 * jax.random.normal(jax.random.PRNGKey(1), (cfg.horizon, 2))

    def plain(z, w0, t0):
        def body(w, zt):
            w_next, r = control._day(w, zt[0], zt[1], params, cfg)
            return w_next, r
        return jnp.sum(jax.lax.scan(body, w0, (z, t0 + jnp.arange(len(z), dtype=jnp.int32)))[1])

    for t0, days in ((0, cfg.horizon), (cfg.horizon - 10, 25)):
        state = env.EnvState(w=jnp.float32(7.0 + t0), t=jnp.int32(t0), feed=jnp.float32(0.0))
        ours = jax.value_and_grad(lambda z, w, s=state: control.plan_return(z, s._replace(w=w), params, cfg),
                                  argnums=(0, 1))(z[:days], state.w)
        autodiff = jax.value_and_grad(plain, argnums=(0, 1))(z[:days], state.w, t0)
        np.testing.assert_allclose(float(ours[0]), float(autodiff[0]), rtol=1e-6)
        np.testing.assert_allclose(np.asarray(ours[1][0]), np.asarray(autodiff[1][0]), rtol=1e-4, atol=1e-7)
        np.testing.assert_allclose(float(ours[1][1]), float(autodiff[1][1]), rtol=1e-4)
        assert float(jnp.max(jnp.abs(ours[1][0][-1]))) > 0 or t0 > 0  # the last day's feed counts


@pytest.mark.slow  # 18 s: make test-all
def test_oracle_agrees_with_scipy_on_a_short_horizon():
    params, cfg = _cage()
    plan = jax.jit(lambda p: control.oracle(p, cfg, EXACT))(params)
    w_ref = np.asarray(SHORT.weight, float)
    res = minimize(lambda f: -_numpy_return(f, w_ref, 0.1), np.full(30, 0.5), method="L-BFGS-B",
                   bounds=[(0.01, 1.0)] * 30, options={"ftol": 1e-14, "gtol": 1e-10, "maxiter": 5000})
    assert res.success
    np.testing.assert_allclose(float(plan.objective), -res.fun, rtol=1e-4)
    np.testing.assert_allclose(np.asarray(plan.rollout.f), res.x, atol=0.02)
    # The jax objective of scipy's schedule is the numpy one (same model, same reward).
    assert _numpy_return(np.asarray(plan.rollout.f, float), w_ref, 0.1) == pytest.approx(float(plan.objective),
                                                                                          rel=1e-4)


@pytest.mark.slow  # the exact solver compiled eagerly (about 12 s): make test-all
def test_oracle_recovers_a_reachable_reference_exactly():
    """Hand-derived: with no feed penalty and a reference grown at f = 0.5, feeding 0.5 every day
    tracks it exactly (objective 0), and nothing else does."""
    w = [6.0]
    for _ in range(30):
        w.append(float(growth.integrate(w[-1], 0.5, 29.7, 5.0, 0.0, P)))
    params, cfg = _cage(np.asarray(w, np.float32), lam=0.0)
    plan = control.oracle(params, cfg, EXACT)
    np.testing.assert_allclose(np.asarray(plan.rollout.f), 0.5, atol=2e-3)
    assert float(plan.objective) > -1e-7


@pytest.mark.slow  # three solver compilations (about 30 s): make test-all
def test_mpc_over_the_whole_period_is_the_oracle():
    params, cfg = _cage()
    oracle = control.oracle(params, cfg, EXACT)
    mpc = control.mpc(params, cfg, cfg.horizon, control.SolverOptions(100, 1e-6, 1))
    np.testing.assert_allclose(np.asarray(mpc.rollout.w), np.asarray(oracle.rollout.w), atol=0.02)
    np.testing.assert_allclose(float(mpc.objective), float(oracle.objective), rtol=1e-4)
    # A one-day window is greedy: it cannot see that today's feed is tomorrow's weight... and does worse.
    myopic = control.mpc(params, cfg, 1, control.SolverOptions(50, 1e-6, 1))
    assert float(myopic.objective) < float(oracle.objective)


@pytest.mark.slow  # MPC over the default 335-day period (about 25 s): make test-all
def test_mpc_does_not_stick_at_a_feeding_bound():
    """Under the L2&L1 reward (feed cost linear in f) a day's plan runs into the lowest feeding level;
    the clipped warm start lets the next day's solve leave it (unclipped, MPC starved the fish from
    day 60 on: MAPE 114 %, objective -88 against the oracle's -7.5)."""
    setup = config.resolve(config.compose(["mdp=tracking", "reward=l2_l1"]))
    params, cfg = setup.params.env, setup.static.env
    mpc = jax.jit(lambda p: control.mpc(p, cfg, 56, setup.baselines.mpc_solver))(params)
    oracle = jax.jit(lambda p: control.oracle(p, cfg, control.SolverOptions(500, 1e-5, 1)))(params)
    assert float(mpc.objective) > 1.05 * float(oracle.objective)  # objectives < 0: within 5 %
    assert float(metrics.summary(mpc.rollout.w, mpc.rollout.w_ref, mpc.rollout.ration)["mape"]) < 2.0


def _table_setup(n_steps=56, dw=10.0, dt=7, gamma=1.0):
    ref = reference.thailand(1, n_steps + 1)
    params, cfg = _cage(ref.weight)
    grid = discretise.make(dw, dt, ref.w0, float(ref.weight[-1]) + 5, cfg.horizon)
    return params, cfg, grid, jnp.float32(gamma)


def _plain_value_iteration(model: dp.TableModel, gamma, n_wbins, sweeps=2000):
    """Value iteration over all states at once (no time-bin ordering), float64 numpy."""
    r, nw, same, go = (np.asarray(x, float) for x in (model.reward, model.next_wbin, model.same_tbin,
                                                        model.carry_on))
    nw = nw.astype(int)
    weight = np.asarray(model.weight, float)[:, :, None, :]
    n_tbins = r.shape[0]
    v = np.zeros((n_tbins, n_wbins))
    tb = np.arange(n_tbins)[:, None, None, None]
    nxt_tb = np.minimum(tb + (1 - same).astype(int), n_tbins - 1)
    for _ in range(sweeps):
        q = np.sum(weight * (r + gamma * go * v[nxt_tb, nw]), -1) / np.maximum(weight.sum(-1), 1)
        if np.array_equal(q.max(-1), v):  # a fixed point: every further sweep gives this q again
            break
        v = q.max(-1)
    return q


@pytest.mark.slow  # 14-16 s each: make test-all
@pytest.mark.parametrize("gamma", [1.0, 0.8])
def test_table_dp_solves_the_sampled_mdp(gamma):
    params, cfg, grid, g = _table_setup(gamma=gamma)
    model = dp.table_model(params, cfg, grid, weights_per_bin=4)
    chex_shape = (grid.n_tbins, grid.n_wbins, cfg.n_actions, 4 * grid.dt)
    assert model.reward.shape == chex_shape and model.weight.shape == chex_shape[:2] + chex_shape[3:]
    solution = dp.solve_table(model, g, tol=1e-7)
    assert solution.q.shape == (grid.n_states, cfg.n_actions)
    plain = _plain_value_iteration(model, gamma, grid.n_wbins)
    np.testing.assert_allclose(np.asarray(solution.q), plain.reshape(solution.q.shape), rtol=1e-5, atol=1e-4)


@pytest.mark.slow  # 19 s: make test-all
def test_dp_value_bounds_every_table_policy():
    params, cfg, grid, g = _table_setup()
    model = dp.table_model(params, cfg, grid, weights_per_bin=4)
    v_star = np.asarray(jnp.max(dp.solve_table(model, g).q, axis=-1))
    keys = jax.random.split(jax.random.PRNGKey(0), 5)
    value = jax.jit(dp.table_policy_value)  # compiled once for the five policies
    for key in keys:  # random tables' greedy policies, as a learner might end with
        policy = qlearning.row_argmax(jax.random.normal(key, (grid.n_states, cfg.n_actions)), axis=-1)
        v = np.asarray(value(model, policy, g))
        assert np.all(v <= v_star + 1e-4)
        assert np.any(v < v_star - 1e-2)


@pytest.mark.slow  # two DPs and the rollouts compiled (about 13 s): make test-all
def test_fine_dp_beats_every_constant_action_and_the_table_dp():
    params, cfg, grid, g = _table_setup()
    w_grid = dp.fine_grid(params.w_ref, 0.25, 0.5, 1.5)
    fine = dp.fine_rollout(dp.solve_fine(params, cfg, w_grid), params, cfg)
    best = float(fine.reward.sum())
    collected = jax.jit(lambda q: evaluate.greedy_rollout(q, params, cfg, grid).reward.sum())  # compiled once
    for a in range(cfg.n_actions):
        q = jnp.zeros((grid.n_states, cfg.n_actions)).at[:, a].set(1.0)
        assert float(collected(q)) <= best + 1e-4
    table = dp.solve_table(dp.table_model(params, cfg, grid, 8), g)
    assert float(collected(table.q)) <= best + 1e-4


@pytest.mark.slow  # 11 s: make test-all
def test_table_search_never_loses_reward_and_finds_better_tables():
    params, cfg, grid, g = _table_setup()
    start = jnp.argmax(dp.solve_table(dp.table_model(params, cfg, grid, 4), g).q, axis=-1)
    objective = lambda p: float(  # noqa: E731
        evaluate.greedy_rollout(jax.nn.one_hot(p, cfg.n_actions), params, cfg, grid).reward.sum())
    one = dp.search_table(start, params, cfg, grid, sweeps=1)
    two = dp.search_table(start, params, cfg, grid, sweeps=2)
    assert objective(start) < objective(one) <= objective(two) + 1e-6
    assert one.shape == start.shape and one.dtype == start.dtype


@pytest.mark.slow  # the suite twice (about 30 s): make test-all
def test_table_search_after_the_dp_is_the_table_search_alone():
    """The suite's table search starts from the table DP's result when both run; alone it solves the
    DP itself: the same table and rollout either way."""
    params, cfg, grid, g = _table_setup()
    points = jax.tree_util.tree_map(lambda x: jnp.stack([x, x]), params._replace(lam=jnp.float32(0.1)))
    points = points._replace(lam=jnp.array([0.1, 0.3], jnp.float32))
    options = suite.Options(names=("table_search", "dp"), dp_weights_per_bin=4, search_sweeps=1)
    both = suite.run(options, points, jnp.stack([g, g]), cfg, grid)
    alone = suite.run(options._replace(names=("table_search",)), points, jnp.stack([g, g]), cfg, grid)
    assert list(both) == ["table_search", "dp"]
    np.testing.assert_array_equal(both["table_search"].extra["q"], alone["table_search"].extra["q"])
    np.testing.assert_array_equal(both["table_search"].rollout.w, alone["table_search"].rollout.w)
    assert both["table_search"].seconds > both["dp"].seconds  # it counts the DP it starts from
    assert not np.array_equal(both["table_search"].extra["q"][0], both["table_search"].extra["q"][1])


def test_farm_table_maps_rations_to_feeding_levels():
    params, cfg = _cage()
    upper, percent = (jnp.asarray(x) for x in farm.check_table(farm.CHART_UPPER_G, farm.CHART_PERCENT))
    level = lambda w: float(farm.table_level(jnp.float32(w), upper, percent, params))  # noqa: E731
    assert level(6.0) == 1.0  # 10 %/day > the model's 3 %: clipped at the largest level
    assert level(500.0) == pytest.approx(2.5 / 3.0, rel=1e-6)
    assert level(5000.0) == pytest.approx(2.0 / 3.0, rel=1e-6)  # beyond the chart: its last rate
    low = env.make_params(P, SHORT.weight, forcing.constant(1), np.array([0.01, 0.5], np.float32))
    assert float(farm.table_level(jnp.float32(500.0), upper, percent, low)) == pytest.approx(0.5)
    with pytest.raises(ValueError, match="increasing"):
        farm.check_table([5.0, 2.0], [3.0, 2.0])
    with pytest.raises(ValueError, match="as many class edges"):
        farm.check_table([5.0, 9.0], [3.0])


def test_constant_ration_reaches_the_final_weight():
    params, cfg = _cage(reference.thailand(1, 121).weight)
    T = farm.tank_temperature(params)
    f = farm.constant_level(params, cfg, T)
    rollout = farm.constant_rollout(params, cfg, f, T)
    assert float(rollout.w[-1]) == pytest.approx(float(params.w_ref[-1]), abs=0.01)
    np.testing.assert_allclose(np.asarray(rollout.f), float(f))


@pytest.mark.slow  # a trained run and every baseline (about 70 s): make test-all
def test_suite_ordering_on_a_trained_run():
    """The oracle collects at least the reward of every Q-learning greedy policy and of every other
    baseline (undiscounted, same reward); the fine DP at least that of the table DP."""
    from aquajax.experiment import pipeline

    setup = config.resolve(config.compose(["mdp=tracking", "reference.last_day=57", "train.episodes=300",
                                           "train.seeds=3", "train.chunk=100", "discretise.w_max=80"]))
    (result,), _ = pipeline.run(setup, progress=False)
    oracle = result.baselines["oracle"].objective
    slack = 1e-4 * abs(oracle)
    assert set(result.baselines) == set(suite.NAMES)
    assert np.all(result.objective <= oracle + slack)
    for name, b in result.baselines.items():
        assert b.objective <= oracle + slack, name
        assert b.rollout.w.shape == (57,) and np.isfinite(b.metrics["mape"])
    assert result.baselines["dp_fine"].objective >= result.baselines["dp"].objective - slack
    assert result.baselines["table_search"].objective >= result.baselines["dp"].objective - slack
    assert result.dp_agreement.shape == (3,) and np.all((0 <= result.dp_agreement) & (result.dp_agreement <= 1))


@pytest.mark.parametrize(
    "override, match",
    [
        ("baselines=[oracle,orcale]", "unknown baseline"),
        ("baselines=[dp,dp]", "twice"),
        ("baselines=oracle", "must be a list"),
        ("baseline_options.mpc_window=0", "mpc_window=0"),
        ("baseline_options.tol=-1", "tol=-1"),
        ("baseline_options.fine_range=[1.2,1.5]", "fine_range"),
        ("baseline_options.farm_percent=[3,2]", "as many class edges"),
    ],
)
def test_bad_baseline_options(override, match):
    with pytest.raises(ValueError, match=match):
        config.resolve(config.compose([override]))
