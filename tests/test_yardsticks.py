"""The yardstick baselines: farm feedback by weighings (no model) and the one-step model inverse."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from aquajax import config
from aquajax.baselines import farm, feedback, inverse, suite
from aquajax.experiment import robustness
from aquajax.sim import env, forcing, growth, reference

P = growth.preset("thailand")
SHORT = reference.thailand(1, 31)  # 30 decision days
CHART = feedback.Chart(*(jnp.asarray(x) for x in farm.check_table(farm.CHART_UPPER_G, farm.CHART_PERCENT)))
RULE = feedback.Rule(weigh_every=7, factor_max=2.0)


def _cage(w_ref=SHORT.weight, growth_params=P, T=29.7, DO=5.0):
    cfg = env.EnvConfig("cage", 11, 1, len(w_ref) - 1, reward_timing="next")
    params = env.make_params(growth_params, w_ref, forcing.constant(len(w_ref), T=T, DO=DO), env.feed_grid(11),
                             lam=0.1)
    return params, cfg


def _first_point(overrides):
    setup = config.resolve(config.compose(overrides))
    first = jax.tree_util.tree_map(lambda x: x[:1], config.batch(setup)[0])
    return setup, first


def _run(overrides, names):
    setup, first = _first_point(overrides)
    s = setup.static
    return suite.run(setup.baselines._replace(names=names), first.env, first.agent.gamma, s.env, s.grid,
                     s.episode_end, s.max_steps)


def test_inverse_tracks_the_default_cage_task():
    found = _run([], ("inverse", "inverse_continuous"))
    mape = {n: float(r.metrics["mape"][0]) for n, r in found.items()}
    assert 0.05 < mape["inverse"] < 0.5  # 0.12 %: the grid's steps of 0.1 in f cost it a little
    assert mape["inverse_continuous"] <= mape["inverse"]
    assert mape["inverse_continuous"] < 0.01  # the reference is reachable every day: it hits it
    target = float(found["inverse"].rollout.w_ref[0, -1])
    assert float(found["inverse_continuous"].metrics["final_weight"][0]) == pytest.approx(target, rel=1e-3)
    levels = np.asarray(env.feed_grid(11, 0.01, 1.0))
    assert np.all(np.min(np.abs(found["inverse"].rollout.f[0][:, None] - levels), axis=1) < 1e-6)  # grid levels
    assert len(np.unique(found["inverse_continuous"].rollout.f[0])) > 100  # levels between them


def test_feedback_beats_the_farm_strawmen():
    found = _run([], ("farm_table", "constant", "feedback"))
    mape = {n: float(r.metrics["mape"][0]) for n, r in found.items()}
    assert mape["feedback"] < 3.0  # 2.07 % (docs/baselines.md)
    assert mape["feedback"] < mape["constant"] / 10 and mape["feedback"] < mape["farm_table"] / 10
    objective = {n: float(r.objective[0]) for n, r in found.items()}
    assert objective["feedback"] > max(objective["constant"], objective["farm_table"])
    extra = found["feedback"].extra
    assert float(extra["scale"][0]) < 1 and float(extra["gain"][0]) > 0  # the chart scaled down, weighings used


def test_feedback_ration_by_hand():
    """A weighing of 8 g on day 0 where the reference says 10 g (20 % short): on day 2, where the
    reference is 12 g, the estimate is 8 * 12 / 10 = 9.6 g (chart class 7-12 g: 8 %), the factor
    1 + 2 * (10 / 8 - 1) = 1.5, the ration 0.5 * 8 % * 9.6 g * 1.5."""
    w_ref = jnp.array([10.0, 11.0, 12.0, 13.0])
    gains = feedback.Gains(scale=jnp.float32(0.5), gain=jnp.float32(2.0))
    last = feedback.weigh(feedback.Weighing(jnp.float32(1.0), jnp.int32(0)), jnp.float32(8.0), jnp.int32(0), 7)
    grams = feedback.ration(last, jnp.int32(2), CHART, w_ref, gains, 2.0)
    assert float(grams) == pytest.approx(0.5 * 0.08 * 9.6 * 1.5, rel=1e-6)
    assert float(feedback.ration(last, jnp.int32(2), CHART, w_ref, gains._replace(gain=jnp.float32(8.0)), 2.0)) \
        == pytest.approx(0.5 * 0.08 * 9.6 * 2.0, rel=1e-6)  # 1 + 8 * 0.25 = 3, capped at 2
    later = feedback.weigh(last, jnp.float32(9.0), jnp.int32(3), 7)  # no weighing on day 3: the day-0 record
    assert (float(later.w), int(later.t)) == (8.0, 0)
    assert int(feedback.weigh(last, jnp.float32(9.0), jnp.int32(14), 7).t) == 14


def test_feedback_policy_never_reads_the_model():
    """The same gains on the same plant give the same rations whatever model the policy is handed
    (here one whose fish grow three times as fast in water 4 C colder, with no oxygen); a
    different plant or a different reference does change them."""
    params, cfg = _cage()
    wrong_growth = P._replace(h=3 * P.h, kmin=0.2 * P.kmin, Topt=P.Topt - 2)
    wrong = env.make_params(wrong_growth, SHORT.weight, forcing.constant(31, T=25.7, DO=0.0),
                            env.feed_grid(5, 0.2, 0.6))
    gains = feedback.Gains(scale=jnp.float32(0.2), gain=jnp.float32(8.0))
    roll = jax.jit(lambda policy, plant: feedback.rollout(policy, cfg, CHART, gains, RULE, jnp.float32(29.7), plant))
    right = roll(params, params)
    np.testing.assert_array_equal(np.asarray(roll(wrong, params).ration), np.asarray(right.ration))
    slower, _ = _cage(growth_params=P._replace(h=0.7 * P.h))
    assert not np.allclose(np.asarray(roll(params, slower).ration), np.asarray(right.ration))
    other_ref = params._replace(w_ref=1.1 * params.w_ref)
    assert not np.allclose(np.asarray(roll(other_ref, params).ration), np.asarray(right.ration))
    assert float(right.ration[0]) == pytest.approx(0.2 * 0.10 * float(SHORT.weight[0]) * 1.0, rel=1e-5)


def test_inverse_picks_the_least_feed_on_ties_and_predicts_with_the_nominal_model():
    """With oxygen below DOmin no feed makes the fish grow: every action predicts the same weight,
    and the inverse feeds the least. On a plant whose fish grow slower than its model says, it
    acts by the model's prediction: less feed than the plant would need, corrected next day."""
    choke, cfg = _cage(DO=0.2)
    state = env.reset(None, choke)[1]
    assert int(jax.jit(inverse.grid_action, static_argnums=2)(state, choke, cfg)) == 0
    f = jax.jit(inverse.continuous_level, static_argnums=3)(state, jnp.float32(29.7), choke, cfg)
    assert float(f) == pytest.approx(float(choke.feed_levels[0]), abs=1e-6)
    params, _ = _cage()
    slow, _ = _cage(growth_params=P._replace(h=0.8 * P.h))
    nominal = jax.jit(lambda plant: inverse.continuous_rollout(params, cfg, jnp.float32(29.7), plant))
    on_model, on_slow = nominal(params), nominal(slow)
    assert float(on_slow.f[0]) == pytest.approx(float(on_model.f[0]), rel=1e-6)  # same weight, same prediction
    assert float(on_slow.w[1]) < float(on_model.w[1])
    assert float(on_slow.f[1]) > float(on_model.f[1])  # short of the reference: more feed


@pytest.mark.slow  # 10 s: make test-all
def test_switched_off_baselines_are_absent():
    setup, first = _first_point(["baselines=[oracle]", "reference.last_day=31"])
    assert setup.baselines.names == ("oracle",)
    results = suite.run(setup.baselines, first.env, first.agent.gamma, setup.static.env, setup.static.grid)
    assert list(results) == ["oracle"]
    assert 0 < float(results["oracle"].metrics["mape"][0]) < 5
    assert config.resolve(config.compose(["baselines=[]"])).baselines.names == ()


def test_the_yardsticks_run_by_default():
    setup = config.resolve(config.compose([]))
    assert {"feedback", "inverse", "inverse_continuous"} <= set(setup.baselines.names)
    assert setup.baselines.weigh_every == 7 and setup.baselines.feedback_factor_max == 2.0


@pytest.mark.parametrize(
    "override, match",
    [
        ("baseline_options.weigh_every=0", "baseline_options.weigh_every=0 is out of range; allowed: a whole number"),
        ("baseline_options.feedback_scale_points=0", "baseline_options.feedback_scale_points=0"),
        ("baseline_options.feedback_scale_range=[0.5,0.1]", "baseline_options.feedback_scale_range=.*low < high"),
        ("baseline_options.feedback_gains=[1,-2]", "baseline_options.feedback_gains=.*numbers >= 0"),
        ("baseline_options.feedback_gains=[]", "baseline_options.feedback_gains=.*non-empty"),
        ("baseline_options.feedback_factor_max=0.5", "baseline_options.feedback_factor_max=0.5"),
    ],
)
def test_bad_yardstick_options(override, match):
    with pytest.raises(ValueError, match=match) as err:
        config.resolve(config.compose([override]))
    assert "\n" not in str(err.value)


def test_suite_checks_the_yardstick_options_itself():
    for options, match in ((suite.Options(weigh_every=0), "baseline_options.weigh_every=0 is out of range; allowed: "
                                                          "a whole number >= 1 steps"),
                           (suite.Options(feedback_gains=()), "feedback_gains=\\[\\] is out of range; allowed: a non-"),
                           (suite.Options(feedback_scale_range=(0.0, 1.0)), "feedback_scale_range"),
                           (suite.Options(feedback_factor_max=float("nan")), "feedback_factor_max=nan")):
        with pytest.raises(ValueError, match=match):
            suite.check_options(options)


@pytest.mark.slow  # the suite and three policies on cages compiled (about 40 s): make test-all
def test_yardsticks_on_disturbed_cages():
    """In aquajax-robustness: with no disturbance each yardstick's cages are its nominal rollout;
    on disturbed cages they spread, and the feedback and the inverses still follow the reference."""
    setup = config.resolve(config.compose(["reference.last_day=57", "discretise.w_max=80",
                                           "baselines=[feedback,inverse,inverse_continuous]"]))
    n_states, n_actions = setup.static.grid.n_states, setup.static.env.n_actions
    fns = robustness.policies(setup, np.zeros((0, n_states, n_actions), np.float32))
    assert list(fns) == ["feedback", "inverse", "inverse_continuous"]
    nominal = _run(["reference.last_day=57", "discretise.w_max=80"], tuple(fns))
    same, _ = robustness.evaluate_policies(setup, fns, config.scenario("none"), cages=16, seed=0)
    spread, _ = robustness.evaluate_policies(setup, fns, config.scenario("all"), cages=16, seed=1)
    for name in fns:  # MAPE in %: inverse_continuous's is 3e-6, float32 rounding apart
        np.testing.assert_allclose(same[name].metrics["mape"], nominal[name].metrics["mape"][0], rtol=1e-5, atol=1e-5)
        assert np.std(spread[name].metrics["final_weight"]) > 0, name
        assert np.median(spread[name].metrics["mape"]) < 10, name
