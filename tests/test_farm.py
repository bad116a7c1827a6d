"""The farm loop on a run: daily advice (the tables' own actions, the shield's band), the
farm-readable policy.csv, tables that keep learning from a farm's records, and every policy in a
measured water record."""

import csv
import json
import re

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from omegaconf import OmegaConf

from aquajax import config
from aquajax.commands import advise, farms
from aquajax.commands import train as cli
from aquajax.evaluation import evaluate, shielding
from aquajax.experiment import robustness
from aquajax.farm import advice, farmsim, online, records, seasons
from aquajax.reporting import rundir
from aquajax.sim import env, growth
from aquajax.tabular import discretise

TINY = ["reference.last_day=57", "discretise.w_max=80", "train.episodes=200", "train.seeds=2", "train.chunk=100",
        "output.progress=false", "baselines=[inverse]", "output.figures=false"]


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    """A finished run directory as aquajax-train writes it (Hydra's record included)."""
    out = tmp_path_factory.mktemp("run")
    cfg = config.compose(TINY)
    (out / ".hydra").mkdir()
    OmegaConf.save(cfg, out / ".hydra" / "config.yaml")
    cli.train_from_config(cfg, out)
    return out


def _model(setup):
    return setup.params.env


def test_advice_on_the_reference_is_the_tables_action_and_policy_csv_row(run_dir):
    setup, q = rundir.load_run(run_dir)
    ref, cfg, grid = setup.reference, setup.static.env, setup.static.grid
    rows = list(csv.DictReader((run_dir / "policy.csv").open()))
    seed = _policy_csv_seed(run_dir, setup, q, rows)
    for t in (0, 10, 30, 55):
        day, weight = int(ref.day[t]), float(ref.weight[t])
        found = advice.advise(setup, q, _model(setup), day, weight, names=("q_seed0", "q_seed1"),
                               shield=advice.Shield(on=False))
        for i in range(2):
            s = int(discretise.state_index(jnp.float32(weight), jnp.int32(t), grid))
            action = int(robustness.deployed_actions(q[i], setup)[s])
            level = float(setup.params.env.feed_levels[action // cfg.n_temp])
            a = found["policies"][f"q_seed{i}"]
            assert a["feeding_level"] == pytest.approx(level)
            assert a["ration_g_per_fish"] == pytest.approx(0.03 * level * weight, rel=1e-6)
            assert a["ration_kg_per_cage"] == pytest.approx(a["ration_g_per_fish"] * setup.stocking / 1000)
        row = next(r for r in rows if int(r["first_day"]) <= day <= int(r["last_day"])
                   and float(r["weight_from_g"]) <= weight < float(r["weight_to_g"] or "inf"))
        assert float(row["feeding_level"]) == pytest.approx(found["policies"][f"q_seed{seed}"]["feeding_level"])


def _policy_csv_seed(run_dir, setup, q, rows):
    """The seed whose table policy.csv writes (the run's best), found by matching its rows."""
    levels = np.asarray(setup.params.env.feed_levels)
    written = np.array([float(r["feeding_level"]) for r in rows])
    for i in range(len(q)):
        deployed = levels[np.asarray(robustness.deployed_actions(q[i], setup))[: len(rows)] // setup.static.env.n_temp]
        if np.allclose(deployed, written):
            return i
    raise AssertionError("policy.csv matches no seed's table")


def _held_predictions(model, cfg, t, weight, steps):
    """Each action's level held for ``steps`` steps from ``weight`` g on step ``t``: the model's weight."""
    state = env.EnvState(w=jnp.float32(weight), t=jnp.int32(t), feed=jnp.float32(0))

    def held(action):
        f, T = env.controls(action, state, model, cfg)
        return shielding.predicted(state, f, T, lambda _: (f, T), model, cfg, steps)

    return np.asarray(jax.jit(jax.vmap(held))(jnp.arange(cfg.n_actions, dtype=jnp.int32)))


@pytest.mark.slow  # 19 s (each action predicted at five states): make test-all
def test_the_shield_keeps_the_advice_in_the_band_whenever_an_action_is(run_dir):
    setup, q = rundir.load_run(run_dir)
    model, cfg, ref = _model(setup), setup.static.env, setup.reference
    band, steps, levels = 0.05, 7, np.asarray(model.feed_levels)
    seen = set()
    for t, factor in [(5, 1.0), (10, 0.8), (20, 1.15), (30, 0.95), (40, 0.6)]:
        day, weight = int(ref.day[t]), float(ref.weight[t]) * factor
        found = advice.advise(setup, q, model, day, weight, next_days=steps, names=("q_seed0",),
                               shield=advice.Shield(band=band, fallback="inverse"))
        a = found["policies"]["q_seed0"]
        target = found["reference_at_next_weighing_g"]
        inside = np.abs(_held_predictions(model, cfg, t, weight, steps) - target) <= band * target
        if inside.any():
            assert inside[int(np.argmin(np.abs(levels - a["feeding_level"])))], (t, factor, a)
            assert a["shield"] in (None, "restricted")
        else:
            assert a["shield"] == "fallback"
        seen.add(a["shield"])
    assert len(seen) >= 2, seen  # the cases exercise the shield, not only its absence


def test_bad_questions_are_one_line_errors(run_dir):
    setup, q = rundir.load_run(run_dir)
    model = _model(setup)
    for kwargs, message in [(dict(day=10, weight=0.0), "weight=0.0 must be a positive"),
                            (dict(day=10, weight=float("nan")), "must be a positive"),
                            (dict(day=57, weight=50.0), "day=57 is outside the culture period's decisions"),
                            (dict(day=0, weight=50.0), "day=0 is outside"),
                            (dict(day=10, weight=50.0, names=("mpc",)), "policy=mpc is not among this run's"),
                            (dict(day=10, weight=50.0, shield=advice.Shield(fallback="oracle")),
                             "shield.fallback='oracle' is unknown")]:
        with pytest.raises(ValueError, match=message):
            advice.advise(setup, q, model, **kwargs)
    beyond = advice.advise(setup, q, model, 10, 500.0, names=("q_seed0",), shield=advice.Shield(on=False))
    assert "beyond the table's grid" in beyond["policies"]["q_seed0"]["note"]
    with pytest.raises(ValueError, match="day= is required"):
        advise.parse([str(run_dir), "weight=5"])


def test_online_learning_moves_only_the_logged_entries_and_nothing_without_records(run_dir, tmp_path):
    setup, q = rundir.load_run(run_dir)
    model = _model(setup)
    empty = online.Logged(*(np.zeros(0, dt) for dt in (int, int, float, int, float)))
    same = online.update(jnp.asarray(q[0]), online.Logged(*(jnp.asarray(x) for x in empty)), jnp.float32(0.1),
                         jnp.float32(0.9))
    np.testing.assert_array_equal(np.asarray(same), q[0])
    path = tmp_path / "farm.csv"
    records.write(path, farmsim.simulated(growth.preset("thailand", h=0.75), days=40, level=0.5, every=7))
    rec = records.load(path)
    logged = online.transitions(setup, rec, model)
    assert len(logged.s) == 39 and logged.discount.min() == 1.0  # days 1..39 learn, day 40 is the next of 39
    updated, summary = online.learn(setup, q, rec, model)
    assert summary["transitions"] == 39
    for i in range(2):
        moved = np.argwhere(updated[i] != q[i])
        logged_pairs = set(zip(logged.s.tolist(), logged.a.tolist(), strict=True))
        assert moved.size and all((s, a) in logged_pairs for s, a in moved.tolist())
    # the first logged day by hand: q[s, a] += alpha * (r + gamma * max q[s'] - q[s, a])
    alpha, gamma = float(setup.params.agent.alpha), float(setup.params.agent.gamma)
    s, a, r, s1 = int(logged.s[0]), int(logged.a[0]), float(logged.r[0]), int(logged.s_next[0])
    one = online.update(jnp.asarray(q[0]), online.Logged(*(jnp.asarray(x[:1]) for x in logged)), jnp.float32(alpha),
                        jnp.float32(gamma))
    expected = q[0][s, a] + alpha * (r + gamma * q[0][s1].max() - q[0][s, a])
    assert float(one[s, a]) == pytest.approx(expected, rel=1e-5)


def test_the_command_learns_from_records_and_writes_its_advice(run_dir, tmp_path, capsys):
    path = tmp_path / "farm.csv"
    records.write(path, farmsim.simulated(growth.preset("thailand", h=0.75), days=30, level=0.5, every=7))
    advise.main([str(run_dir), "day=30", "weight=40", f"records={path}", "policy=q_seed0,inverse",
                 "shield.fallback=inverse"])
    shown = capsys.readouterr().out
    assert "q_seed0" in shown and "inverse" in shown and "tables updated from 29 logged days" in shown
    assert (run_dir / "online" / "q_tables.npz").is_file() and (run_dir / "advice.json").is_file()
    found = json.loads((run_dir / "advice.json").read_text())
    target = found["reference_at_next_weighing_g"]
    gap = {n: abs(a["predicted_weight_g"] - target) for n, a in found["policies"].items()}
    assert found["recommended"] == min(gap, key=gap.get)  # the nearest prediction to the reference
    best = found["policies"][found["recommended"]]
    assert f"[aquajax] feed today (day 30, fish of 40 g): {best['ration_kg_per_cage']:.3f} kg per cage" in shown


@pytest.mark.slow  # three waters, each policy compiled for each: make test-all
def test_every_policy_in_a_measured_water_record(run_dir, tmp_path):
    """The run's own water as a record reproduces the nominal rollouts; a cooler record changes them."""
    setup, q = rundir.load_run(run_dir)
    fns = robustness.policies(setup, q, setup.baselines)
    none = config.scenario("none", {})
    same = tmp_path / "same.csv"
    same.write_text("day,temperature,DO\n1,29.7,5\n57,29.7,5\n")
    cool = tmp_path / "cool.csv"
    cool.write_text("day,temperature,DO\n1,28.0,5\n57,28.5,2\n")
    nominal, _ = robustness.evaluate_policies(setup, fns, none, cages=2, seed=0)
    recorded, _ = robustness.evaluate_policies(setup, fns, none, cages=2, seed=0,
                                               water=rundir.measured_water(run_dir, str(same)))
    cooler, _ = robustness.evaluate_policies(setup, fns, none, cages=2, seed=0,
                                             water=rundir.measured_water(run_dir, str(cool)))
    for name in nominal:
        np.testing.assert_array_equal(recorded[name].metrics["final_weight"], nominal[name].metrics["final_weight"])
        assert np.all(cooler[name].metrics["final_weight"] != nominal[name].metrics["final_weight"]), name
    with pytest.raises(ValueError, match="does not exist"):
        rundir.measured_water(run_dir, str(tmp_path / "none.csv"))


def _season(run_dir, strategies, scenario="all", **options):
    """Rows and raw results of :func:`aquajax.farm.seasons.simulate` on the tiny run."""
    setup, q = rundir.load_run(run_dir)
    found, plants = seasons.simulate(setup, q, config.scenario(scenario, {}),
                                   seasons.Options(strategies=strategies, **options))
    return setup, q, found, plants


@pytest.mark.slow  # 24 s: make test-all
def test_a_farm_seen_exactly_is_the_rollout_the_run_judges(run_dir):
    """With the nominal fish, exact weighings and the water measured, the estimate is the truth and
    each strategy's season is its rollout on the nominal model."""
    setup, q, found, _ = _season(run_dir, ("table", "table_online"), scenario="none", farms=2, cv=0.0, every=1000)
    cfg, grid, model = setup.static.env, setup.static.grid, setup.params.env
    for i in range(2):
        rollout = evaluate.policy_rollout(robustness.deployed_actions(q[i], setup), model, cfg, grid)
        np.testing.assert_allclose(found["table"].days.w[i], rollout.w[1:], rtol=1e-5)
        np.testing.assert_allclose(found["table"].days.ration[i], rollout.ration, rtol=1e-5)
        np.testing.assert_allclose(found["table"].days.w_hat[i], rollout.w[:-1], rtol=1e-5)
    # no weighing after stocking: nothing to learn from, the learning tables are the tables
    np.testing.assert_array_equal(found["table_online"].days.ration, found["table"].days.ration)
    assert np.all(found["table"].days.shield == -1)


@pytest.mark.slow  # 60 s (the shield's predictions compiled twice): make test-all
def test_the_shields_band_from_always_falling_back_to_never_acting(run_dir):
    _, _, tight, _ = _season(run_dir, ("table_shield", "dp_fine"), farms=4, band=1e-7)
    assert np.all(tight["table_shield"].days.shield == 2)  # nothing lands within 1e-7 of the reference
    np.testing.assert_allclose(tight["table_shield"].days.ration, tight["dp_fine"].days.ration, rtol=1e-6)
    _, _, loose, _ = _season(run_dir, ("table_shield", "table"), farms=4, band=0.99)
    assert np.all(loose["table_shield"].days.shield == 0)
    np.testing.assert_array_equal(loose["table_shield"].days.ration, loose["table"].days.ration)


def test_weighings_are_unbiased_with_the_error_of_a_sample():
    keys = jax.random.split(jax.random.PRNGKey(0), 4000)
    mean, sd = jax.vmap(lambda k: seasons.weigh(k, jnp.float32(100.0), 25, 0.2))(keys)
    assert float(jnp.mean(mean)) == pytest.approx(100.0, abs=0.1)
    assert float(jnp.std(mean)) == pytest.approx(100.0 * 0.2 / 5, rel=0.05)
    assert float(jnp.mean(sd)) == pytest.approx(20.0, rel=0.03)


@pytest.mark.slow  # 21 s: make test-all
def test_recalibration_brings_each_farms_h_towards_its_own(run_dir):
    """Refitting to a farm's weighings: the fitted h is nearer the farm's true h than the nominal one."""
    setup, _, found, plants = _season(run_dir, ("dp_fine",), scenario="coefficients", farms=6, n_weighed=200,
                                      cv=0.1, every=5)
    _, days, firsts, models, _, _ = found["dp_fine"]
    fitted, rejected = seasons.recalibrated(models, firsts, days, setup, seasons.Options(n_weighed=200, every=5))
    assert rejected == 0
    true_h, nominal_h = np.asarray(plants.growth.h), float(setup.params.env.growth.h)
    before = np.abs(nominal_h / true_h - 1)
    after = np.abs(np.asarray(fitted.growth.h) / true_h - 1)
    assert np.median(after) < 0.5 * np.median(before), (after, before)


def test_bad_farm_settings_are_one_line_errors(tmp_path):
    """Refused before the run directory is read (``tmp_path`` is none)."""
    run_dir = tmp_path
    for argv, message in (
            (["farms=0"], "farms=0 is out of range; allowed: a whole number >= 1"),
            (["n_weighed=1"], "n_weighed=1 is out of range; allowed: a whole number >= 2"),
            (["cv=1.5"], "cv=1.5 is out of range; allowed: [0, 1)"),
            (["shield.band=0"], "shield.band=0.0 is out of range"),
            (["strategies=table,best"], "strategies=['table', 'best'] must list one or more of"),
            (["farms=many"], "farms='many' must be a whole number"),
            (["weather=sunny"], "unknown setting 'weather'"),
            (["disturbance=hail"], "disturbance='hail' is unknown"),
            (["online.alpha=2"], "online.alpha=2.0 is out of range; allowed: (0, 1]")):
        with pytest.raises(ValueError, match=re.escape(message)):
            farms.run(*_parsed(run_dir, argv))


def _parsed(run_dir, argv):
    run, name, fields, options = farms.parse([str(run_dir), *argv])
    return run, name, fields, options


@pytest.mark.slow  # 27 s (two strategies compiled, the figure drawn): make test-all
def test_the_command_writes_the_strategies_table(run_dir, capsys):
    farms.main([str(run_dir), "farms=4", "mpc_farms=0", "strategies=table,mpc,inverse"])
    written = json.loads((run_dir / "farms" / "all" / "farms.json").read_text())
    rows = written["strategies"]
    assert list(rows) == ["table", "inverse"]  # mpc on mpc_farms=0 farms: left out
    assert rows["table"]["cages"] == 4 and 0 <= rows["table"]["share_within_5pct"] <= 1
    assert rows["inverse"]["mape"]["p50"] < rows["table"]["mape"]["p95"]
    assert (run_dir / "farms" / "all" / "farms.png").is_file()
    assert "inverse" in capsys.readouterr().out


@pytest.mark.slow  # MPC every day on two farms, refitted twice: make test-all
def test_mpc_on_a_recalibrated_model_runs_the_season(run_dir):
    setup, _, found, plants = _season(run_dir, ("mpc", "mpc_recalibrated"), scenario="coefficients", farms=2,
                                      mpc_farms=2, recalibrate=20, n_weighed=200, every=5)
    for name in ("mpc", "mpc_recalibrated"):
        assert found[name].outcome.cages == 2 and np.all(np.isfinite(found[name].days.w))
    h = np.asarray(found["mpc_recalibrated"].models.growth.h)
    assert not np.allclose(h, float(setup.params.env.growth.h))  # refitted, not the nominal model
    row = seasons.summarise("mpc_recalibrated", found["mpc_recalibrated"], plants, 100.0, setup.params.env.growth)
    assert set(row["coefficient_error_pct"]) == {"h", "kmin"}


@pytest.mark.slow  # 18 s: make test-all
def test_a_learning_table_carries_what_it_learnt_into_the_next_season(run_dir):
    """Weekly weighings judge a week's state once the farm has left it, so a table learns for the
    next season: season one is the table's, season two differs on farms whose states it changed."""
    _, _, found, _ = _season(run_dir, ("table", "table_online", "table_dyna"), farms=4, seasons=2, cv=0.05)
    assert len(found["table"].median_mape_by_season) == 1
    for learning in ("table_online", "table_dyna"):
        assert len(found[learning].median_mape_by_season) == 2
        assert np.any(found[learning].days.ration != found["table"].days.ration)
    assert np.any(found["table_dyna"].days.ration != found["table_online"].days.ration)


@pytest.mark.slow  # 20 s (a season, two refits and a search compiled): make test-all
def test_a_replanned_table_is_searched_on_the_farms_refitted_model(run_dir):
    """Between two seasons on farms that are the nominal model, weighed almost exactly: the refit is
    the nominal model (to the fit's precision), and the table search started from the table's
    actions collects at least their reward on it (it keeps an action only where it does better)."""
    setup, q, found, plants = _season(run_dir, ("table",), scenario="none", farms=2, cv=1e-4)
    _, days, firsts, _, _, _ = found["table"]
    actions = jax.vmap(lambda t: robustness.deployed_actions(t, setup))(jnp.asarray(q))
    options = seasons.Options(farms=2, cv=1e-4)
    searched, models, rejected = seasons.replanned(actions, firsts, days, plants, setup, options)
    assert rejected == 0 and searched.shape == actions.shape
    np.testing.assert_allclose(np.asarray(models.growth.h), float(setup.params.env.growth.h), rtol=1e-2)
    cfg, grid = setup.static.env, setup.static.grid
    for i in range(2):
        plan = jax.tree_util.tree_map(lambda x, i=i: x[i], models)._replace(w0=jnp.float32(firsts[i, 0]))
        reward = [float(jnp.sum(evaluate.policy_rollout(a[i], plan, cfg, grid).reward)) for a in (actions, searched)]
        assert reward[1] >= reward[0] - 1e-6, reward


@pytest.mark.slow  # three seasons of 8 farms, two refits of each: make test-all
def test_a_replanned_table_gets_better_and_not_worse_from_season_to_season(run_dir):
    """On a fixed set of farms of every disturbance: the tables re-solved on each farm's refitted
    model beat the first season in every later one, alone and shielded, and alone they do not get
    worse from one season to the next. Shielded, seasons two and three are within 5 % of each
    other: each season draws its own weighings, and on these farms the same shielded tables' median
    moves by 2 % between three draws of them (13.37-13.68 %)."""
    _, _, found, _ = _season(run_dir, seasons.REPLANNED, farms=8, seasons=3)
    for name in seasons.REPLANNED:
        first, second, third = found[name].median_mape_by_season
        assert second < first and third < first, (name, first, second, third)
        assert found[name].refits_refused == 0
    alone = found["table_replan"].median_mape_by_season
    assert alone[2] <= alone[1], alone
    shielded = found["table_replan_shield"].median_mape_by_season
    assert abs(shielded[2] - shielded[1]) <= 0.05 * shielded[1], shielded


def test_the_farms_truth_is_a_growth_preset():
    _, _, _, options = farms.parse(["run", "truth=paper"])
    assert options.truth == "paper"
    with pytest.raises(ValueError, match=r"truth='mars' is unknown; allowed: \['authors_code', 'paper', 'thailand', "
                                         r"'tilapia_fb4'\]"):
        farms.parse(["run", "truth=mars"])
    with pytest.raises(ValueError, match="truth='mars' is unknown"):
        seasons.check(seasons.Options(truth="mars"))


@pytest.mark.slow  # two simulations of 4 farms (compiled): make test-all
def test_a_truth_that_is_the_runs_model_changes_nothing_and_another_moves_the_fish(run_dir):
    setup, q = rundir.load_run(run_dir)
    scenario = config.scenario("none")
    base = seasons.Options(farms=4, mpc_farms=0, strategies=("inverse",))
    nominal, _ = seasons.simulate(setup, q, scenario, base)
    same, _ = seasons.simulate(setup, q, scenario, base._replace(truth="thailand"))
    np.testing.assert_array_equal(same["inverse"].outcome.metrics["mape"], nominal["inverse"].outcome.metrics["mape"])
    other, plants = seasons.simulate(setup, q, scenario, base._replace(truth="paper"))
    assert float(plants.growth.Tmin[0]) == 24.0
    assert not np.array_equal(other["inverse"].outcome.metrics["final_weight"],
                              nominal["inverse"].outcome.metrics["final_weight"])


@pytest.mark.slow  # two strategies on 2 farms, refits included: make test-all
def test_the_recalibrated_inverse_on_a_farm_that_is_the_model_is_the_inverse(run_dir):
    """Certainty-equivalent adaptive control: on farms that are the nominal model, weighed without
    error, the refitted model is the nominal one (to the fit's precision), and so are the rations."""
    setup, q = rundir.load_run(run_dir)
    options = seasons.Options(farms=2, mpc_farms=0, strategies=("inverse", "inverse_recalibrated"), cv=1e-6,
                              recalibrate=14)
    found, _ = seasons.simulate(setup, q, config.scenario("none"), options)
    plain, adaptive = found["inverse"].outcome.metrics, found["inverse_recalibrated"].outcome.metrics
    np.testing.assert_allclose(adaptive["mape"], plain["mape"], rtol=1e-2)
    np.testing.assert_allclose(adaptive["final_weight"], plain["final_weight"], rtol=1e-3)
    assert found["inverse_recalibrated"].refits_refused == 0


def test_a_growth_bias_follows_the_weighings_within_its_range():
    """Growth as expected leaves the bias; a weighing showing half (twice) the expected growth moves
    it by 0.5 (2) to the step's power; no growth expected leaves it; the range bounds it."""
    one = jnp.float32(1.0)
    assert float(seasons.learnt_bias(one, 100.0, 110.0, 110.0, 0.5)) == pytest.approx(1.0)
    assert float(seasons.learnt_bias(one, 100.0, 110.0, 105.0, 0.5)) == pytest.approx(0.5**0.5)
    assert float(seasons.learnt_bias(jnp.float32(1.5), 100.0, 110.0, 120.0, 1.0)) == pytest.approx(3.0)
    assert float(seasons.learnt_bias(jnp.float32(1.5), 100.0, 100.0, 120.0, 1.0)) == pytest.approx(1.5)
    low, high = seasons.BIAS_RANGE
    assert float(seasons.learnt_bias(jnp.float32(3.0), 100.0, 110.0, 200.0, 1.0)) == pytest.approx(high)
    assert float(seasons.learnt_bias(one, 100.0, 110.0, 90.0, 1.0)) == pytest.approx(low)


@pytest.mark.slow  # two strategies on 2 farms: make test-all
def test_the_biased_inverse_on_a_farm_seen_exactly_is_the_inverse(run_dir):
    """A residual learner on farms that are the nominal model, weighed exactly: every weighing shows
    the growth expected, the bias stays 1 and the rations are the inverse's."""
    setup, q = rundir.load_run(run_dir)
    options = seasons.Options(farms=2, mpc_farms=0, strategies=("inverse", "inverse_bias"), cv=0.0)
    found, _ = seasons.simulate(setup, q, config.scenario("none"), options)
    np.testing.assert_allclose(found["inverse_bias"].days.ration, found["inverse"].days.ration, rtol=1e-5)
    np.testing.assert_allclose(found["inverse_bias"].days.w_hat, found["inverse"].days.w_hat, rtol=1e-5)


def test_the_model_based_update_backs_up_every_action_with_the_farms_growth(run_dir):
    """One logged day of a farm that is the model: its growth bias is 1, the fed action's entry is
    Q-learning's step on the model's transition, every other action of the state is re-valued with
    its own model transition, and no other state moves. A farm growing 10 % more than the model that
    day moves every action's next weight up by 10 %."""
    setup, q = rundir.load_run(run_dir)
    model, cfg, grid = _model(setup), setup.static.env, setup.static.grid
    alpha, gamma = jnp.float32(0.5), jnp.float32(setup.params.agent.gamma)
    w, t, a = jnp.float32(20.0), jnp.int32(10), 4
    state = env.EnvState(w=w, t=t, feed=jnp.float32(0.0))

    def next_weight(action):
        f, T = env.controls(jnp.int32(action), state, model, cfg)
        return float(shielding.predicted(state, f, T, shielding.held(f, T), model, cfg, 1)), float(f), float(T)

    w1, f, T = next_weight(a)
    grams = float(growth.daily_ration(w, f, model.growth))

    def update(w_next):
        day = [jnp.asarray([x], dtype) for x, dtype in ((w, jnp.float32), (w_next, jnp.float32), (t, jnp.int32),
                                                         (grams, jnp.float32), (T, jnp.float32))]
        return np.asarray(online.model_update(jnp.asarray(q[0]), *day, alpha, gamma, model, cfg, grid))

    def expected(action, scale):
        w_next, f_a, _ = next_weight(action)
        r, _ = env.reward(w, jnp.float32(w_next * scale), t, jnp.float32(f_a), model, cfg)
        s1 = int(discretise.state_index(jnp.float32(w_next * scale), t + 1, grid))
        return q[0][s][action] + 0.5 * (float(r) + float(gamma) * q[0][s1].max() - q[0][s][action])

    s = int(discretise.state_index(w, t, grid))
    exact = update(w1)
    logged = online.days_logged(*(jnp.asarray([x]) for x in (w, w1)), jnp.asarray([t]), jnp.asarray([grams]),
                                jnp.asarray([T]), model, cfg, grid)
    assert int(logged.a[0]) == a
    q_learning = np.asarray(online.update(jnp.asarray(q[0]), logged, alpha, gamma))
    assert exact[s, a] == pytest.approx(q_learning[s, a], rel=1e-5)
    for action in range(cfg.n_actions):
        assert exact[s, action] == pytest.approx(expected(action, 1.0), rel=1e-4, abs=1e-6)
    others = np.ones(len(q[0]), bool)
    others[s] = False
    np.testing.assert_array_equal(exact[others], q[0][others])
    faster = update(1.1 * w1)
    for action in range(cfg.n_actions):
        assert faster[s, action] == pytest.approx(expected(action, 1.1), rel=1e-4, abs=1e-6)
