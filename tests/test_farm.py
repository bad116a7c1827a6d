"""The farm loop on a run: daily advice (the tables' own actions, the shield's band), the
farm-readable policy.csv, tables that keep learning from a farm's records, and every policy in a
measured water record."""

import csv

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from omegaconf import OmegaConf

from aquajax import advise, cli, config, discretise, env, farmsim, growth, online, records, robustness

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
    setup, q = robustness.load_run(run_dir)
    ref, cfg, grid = setup.reference, setup.static.env, setup.static.grid
    rows = list(csv.DictReader((run_dir / "policy.csv").open()))
    seed = _policy_csv_seed(run_dir, setup, q, rows)
    for t in (0, 10, 30, 55):
        day, weight = int(ref.day[t]), float(ref.weight[t])
        advice = advise.advise(setup, q, _model(setup), day, weight, names=("q_seed0", "q_seed1"),
                               shield=advise.Shield(on=False))
        for i in range(2):
            s = int(discretise.state_index(jnp.float32(weight), jnp.int32(t), grid))
            action = int(robustness.deployed_actions(q[i], setup)[s])
            level = float(setup.params.env.feed_levels[action // cfg.n_temp])
            a = advice["policies"][f"q_seed{i}"]
            assert a["feeding_level"] == pytest.approx(level)
            assert a["ration_g_per_fish"] == pytest.approx(0.03 * level * weight, rel=1e-6)
            assert a["ration_kg_per_cage"] == pytest.approx(a["ration_g_per_fish"] * setup.stocking / 1000)
        row = next(r for r in rows if int(r["first_day"]) <= day <= int(r["last_day"])
                   and float(r["weight_from_g"]) <= weight < float(r["weight_to_g"] or "inf"))
        assert float(row["feeding_level"]) == pytest.approx(advice["policies"][f"q_seed{seed}"]["feeding_level"])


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
        return advise.predicted(state, f, T, lambda _: (f, T), model, cfg, steps)

    return np.asarray(jax.jit(jax.vmap(held))(jnp.arange(cfg.n_actions, dtype=jnp.int32)))


@pytest.mark.slow  # 19 s (each action predicted at five states): make test-all
def test_the_shield_keeps_the_advice_in_the_band_whenever_an_action_is(run_dir):
    setup, q = robustness.load_run(run_dir)
    model, cfg, ref = _model(setup), setup.static.env, setup.reference
    band, steps, levels = 0.05, 7, np.asarray(model.feed_levels)
    seen = set()
    for t, factor in [(5, 1.0), (10, 0.8), (20, 1.15), (30, 0.95), (40, 0.6)]:
        day, weight = int(ref.day[t]), float(ref.weight[t]) * factor
        advice = advise.advise(setup, q, model, day, weight, next_days=steps, names=("q_seed0",),
                               shield=advise.Shield(band=band, fallback="inverse"))
        a = advice["policies"]["q_seed0"]
        target = advice["reference_at_next_weighing_g"]
        inside = np.abs(_held_predictions(model, cfg, t, weight, steps) - target) <= band * target
        if inside.any():
            assert inside[int(np.argmin(np.abs(levels - a["feeding_level"])))], (t, factor, a)
            assert a["shield"] in (None, "restricted")
        else:
            assert a["shield"] == "fallback"
        seen.add(a["shield"])
    assert len(seen) >= 2, seen  # the cases exercise the shield, not only its absence


def test_bad_questions_are_one_line_errors(run_dir):
    setup, q = robustness.load_run(run_dir)
    model = _model(setup)
    for kwargs, message in [(dict(day=10, weight=0.0), "weight=0.0 must be a positive"),
                            (dict(day=10, weight=float("nan")), "must be a positive"),
                            (dict(day=57, weight=50.0), "day=57 is outside the culture period's decisions"),
                            (dict(day=0, weight=50.0), "day=0 is outside"),
                            (dict(day=10, weight=50.0, names=("mpc",)), "policy=mpc is not among this run's"),
                            (dict(day=10, weight=50.0, shield=advise.Shield(fallback="oracle")),
                             "shield.fallback='oracle' is unknown")]:
        with pytest.raises(ValueError, match=message):
            advise.advise(setup, q, model, **kwargs)
    beyond = advise.advise(setup, q, model, 10, 500.0, names=("q_seed0",), shield=advise.Shield(on=False))
    assert "beyond the table's grid" in beyond["policies"]["q_seed0"]["note"]
    with pytest.raises(ValueError, match="day= is required"):
        advise.parse([str(run_dir), "weight=5"])


def test_online_learning_moves_only_the_logged_entries_and_nothing_without_records(run_dir, tmp_path):
    setup, q = robustness.load_run(run_dir)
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


@pytest.mark.slow  # three waters, each policy compiled for each: make test-all
def test_every_policy_in_a_measured_water_record(run_dir, tmp_path):
    """The run's own water as a record reproduces the nominal rollouts; a cooler record changes them."""
    setup, q = robustness.load_run(run_dir)
    fns = robustness.policies(setup, q, setup.baselines)
    none = robustness.config.scenario("none", {})
    same = tmp_path / "same.csv"
    same.write_text("day,temperature,DO\n1,29.7,5\n57,29.7,5\n")
    cool = tmp_path / "cool.csv"
    cool.write_text("day,temperature,DO\n1,28.0,5\n57,28.5,2\n")
    nominal, _ = robustness.evaluate_policies(setup, fns, none, cages=2, seed=0)
    recorded, _ = robustness.evaluate_policies(setup, fns, none, cages=2, seed=0,
                                               water=robustness.measured_water(run_dir, str(same)))
    cooler, _ = robustness.evaluate_policies(setup, fns, none, cages=2, seed=0,
                                             water=robustness.measured_water(run_dir, str(cool)))
    for name in nominal:
        np.testing.assert_array_equal(recorded[name].metrics["final_weight"], nominal[name].metrics["final_weight"])
        assert np.all(cooler[name].metrics["final_weight"] != nominal[name].metrics["final_weight"]), name
    with pytest.raises(ValueError, match="does not exist"):
        robustness.measured_water(run_dir, str(tmp_path / "none.csv"))
