"""Robustness: every policy on disturbed cages; disturbance=none reproduces the run; training under
disturbance with zero spread is the nominal training."""

import json

import commands
import jax
import numpy as np
import pytest
from omegaconf import OmegaConf

from aquajax import config
from aquajax.commands import robustness as robustness_command
from aquajax.experiment import pipeline, robustness
from aquajax.sim import disturbance, growth

TINY = ["reference.last_day=57", "discretise.w_max=80", "train.episodes=200", "train.seeds=2", "train.chunk=100",
        "output.progress=false"]


def _scenario(name):
    return disturbance.from_config(OmegaConf.to_container(OmegaConf.load(config.conf_dir() / "disturbance"
                                                                         / f"{name}.yaml")))


@pytest.fixture(scope="module")
def trained():
    setup = config.resolve(config.compose(TINY + ["baselines=[oracle,dp,farm_table,constant,mpc]"]))
    (result,), _ = pipeline.run(setup, progress=False)
    return setup, result


@pytest.mark.slow  # the trained fixture (every baseline, MPC included) and each policy on cages: make test-all
def test_no_disturbance_reproduces_the_runs_own_metrics(trained):
    setup, result = trained
    fns = robustness.policies(setup, result.q)
    outcomes, _ = robustness.evaluate_policies(setup, fns, _scenario("none"), cages=8, seed=0, mpc_cages=2)
    for i in range(setup.seeds):
        for name in ("mape", "final_weight", "total_food"):
            np.testing.assert_array_equal(outcomes[f"q_seed{i}"].metrics[name], result.metrics[name][i])
    for name in ("oracle", "dp", "farm_table", "constant", "mpc"):  # recomputed: equal to solver rounding
        np.testing.assert_allclose(outcomes[name].metrics["mape"], result.baselines[name].metrics["mape"],
                                   rtol=1e-4)
    assert outcomes["mpc"].cages == 2 and outcomes["oracle"].cages == 8


@pytest.mark.slow  # the trained fixture (every baseline, MPC included) and each policy on cages: make test-all
def test_disturbed_cages_spread_and_summaries_agree_with_numpy(trained):
    setup, result = trained
    fns = robustness.policies(setup, result.q)
    outcomes, _ = robustness.evaluate_policies(setup, fns, _scenario("all"), cages=64, seed=1, mpc_cages=0)
    target = float(setup.params.env.w_ref[-1])
    for name, o in outcomes.items():
        x = o.metrics["final_weight"]
        assert np.std(x) > 0, name  # the cages differ
        row = robustness.summarise(o, target)
        np.testing.assert_allclose([row["final_weight"][f"p{p}"] for p in robustness.PERCENTILES],
                                   np.percentile(x, robustness.PERCENTILES))
        assert row["share_within_5pct"] == pytest.approx(np.mean(np.abs(x - target) <= 0.05 * target))
    again, _ = robustness.evaluate_policies(setup, fns, _scenario("all"), cages=64, seed=1, mpc_cages=0)
    np.testing.assert_array_equal(again["q_seed0"].metrics["mape"], outcomes["q_seed0"].metrics["mape"])


@pytest.mark.slow  # three trainings, each compiled anew (about 50 s): make test-all
def test_training_under_a_zero_spread_disturbance_is_nominal_training():
    base = ["train.episodes=100", "train.seeds=2", "train.chunk=50", "baselines=[]", "train.envs_per_run=3"]
    (nominal,), _ = pipeline.run(config.resolve(config.compose(base)), progress=False)
    zero_setup = config.resolve(config.compose(base + ["train.disturbance=true"]))  # the `none` scenario
    assert zero_setup.static.per_env_systems
    (zero,), _ = pipeline.run(zero_setup, progress=False)
    # The same arithmetic, compiled into differently fused kernels (shared or per-env systems), may
    # round differently (XLA:CPU contracts a multiply and an add into one FMA within a kernel).
    np.testing.assert_allclose(zero.q, nominal.q, rtol=1e-6, atol=0)
    np.testing.assert_array_equal(np.argmax(zero.q, -1), np.argmax(nominal.q, -1))
    (disturbed,), _ = pipeline.run(config.resolve(config.compose(base + ["disturbance=all", "train.disturbance=true"])),
                                   progress=False)
    assert not np.array_equal(nominal.q, disturbed.q)
    with pytest.raises(ValueError, match="train.disturbance='yes' must be true or false"):
        config.resolve(config.compose(base + ["train.disturbance=yes"]))


def _robustness_cli(args, cwd):
    return commands.run("aquajax.commands.robustness", args, cwd)


@pytest.mark.e2e
def test_robustness_command_on_a_run_directory(tmp_path):
    run = tmp_path / "run"
    train = commands.run("aquajax.commands.train", [*TINY, "baselines=[oracle,constant]", "output.figures=false",
                                         f"hydra.run.dir={run}"], tmp_path)
    assert train.returncode == 0, train.stderr
    proc = _robustness_cli([str(run), "disturbance=temperature", "cages=32", "seed=3", "mpc_cages=0"], tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert "robustness under disturbance=temperature" in proc.stdout
    payload = json.loads((run / "robustness" / "temperature" / "robustness.json").read_text())
    assert (run / "robustness" / "temperature" / "robustness.png").is_file()
    assert set(payload["policies"]) == {"q_seed0", "q_seed1", "q_shield_seed0", "q_shield_seed1", "oracle", "constant"}
    assert payload["shield"] == {"band": 0.05, "every": 7} and payload["over_seeds_shielded"]["seeds"] == 2
    for row in payload["policies"].values():
        for metric in ("mape", "final_weight", "total_food", "fcr"):
            assert set(row[metric]) == {"mean", "std", "p5", "p25", "p50", "p75", "p95"}
        assert 0 <= row["share_within_5pct"] <= 1 and row["cages"] == 32
    bad = _robustness_cli([str(run), "disturbance=storm"], tmp_path)
    assert bad.returncode == 2 and "disturbance='storm' is unknown" in bad.stderr
    assert len(bad.stderr.strip().splitlines()) == 1
    missing = _robustness_cli([str(tmp_path / "nowhere")], tmp_path)
    assert missing.returncode == 2 and "not a finished aquajax run directory" in missing.stderr


def test_the_learnt_policies_are_summarised_over_their_seeds():
    def row(p50, p95, share, feed):
        return {"mape": {"p50": p50, "p95": p95}, "share_within_5pct": share, "total_food": {"p50": feed}}

    rows = {"q_seed0": row(4.0, 9.0, 0.5, 300.0), "q_seed1": row(6.0, 11.0, 1.0, 310.0),
            "q_seed2": row(5.0, 30.0, 0.0, 320.0), "inverse": row(0.1, 0.2, 1.0, 900.0)}
    found = robustness.over_seeds(rows)
    assert found["seeds"] == 3
    assert found["mape_p50"] == {"median": 5.0, "min": 4.0, "max": 6.0}
    assert found["mape_p95"]["median"] == 11.0 and found["share_within_5pct"]["median"] == 0.5
    assert found["feed_p50"] == {"median": 310.0, "min": 300.0, "max": 320.0}
    assert robustness.over_seeds({"inverse": rows["inverse"]}) is None
    assert "over the 3 seeds (median, range): MAPE 5.00 (4.00-6.00)" in robustness_command.table(
        {k: dict(v, cages=8, seconds=0.1, final_weight={"p50": 400.0}, mape=dict(v["mape"], p5=0.0))
         for k, v in rows.items()}, "all")


def test_water_that_leaves_the_fish_nothing_to_grow_on_is_reported(caplog):
    """27.7 C lies inside thailand's [27.64, 31.76] C, but its temperature factor is about 0.017."""
    with caplog.at_level("WARNING"):
        config.resolve(config.compose(["baselines=[]"]))
    assert "can hardly grow" not in caplog.text
    with caplog.at_level("WARNING"):
        setup = config.resolve(config.compose(["baselines=[]", "system.temperature=27.7"]))
    assert "system.temperature=27.7, DO=5, UIA=0: the water leaves the growth model's fish 1.7 % of" in caplog.text
    horizon = setup.static.env.horizon
    poor = disturbance.draw(jax.random.PRNGKey(0), setup.params.env, _scenario("none"), 4, "cage")
    assert robustness.poor_water_share(poor, horizon) == 1.0
    nominal = config.resolve(config.compose(["baselines=[]"]))
    plants = disturbance.draw(jax.random.PRNGKey(0), nominal.params.env, _scenario("all"), 64, "cage")
    assert robustness.poor_water_share(plants, horizon) < 0.05


def test_a_water_record_alone_unless_a_disturbance_is_given():
    _, chosen = robustness_command.parse(["run", "forcing=water.csv"])
    assert chosen.scenario_name == "none"
    _, chosen = robustness_command.parse(["run", "forcing=water.csv", "disturbance=all"])
    assert chosen.scenario_name == "all"
    assert robustness_command.parse(["run"])[1].scenario_name == "all"


@pytest.mark.slow  # the trained fixture: make test-all
def test_a_truth_other_than_the_planner_changes_the_fish_not_the_plans(trained):
    """truth= the run's own preset changes nothing; another preset is the fish's model (the
    policies, made from the run's setup once, are the same functions either way)."""
    setup, result = trained
    fns = robustness.policies(setup, result.q)
    fns = {name: fns[name] for name in ("q_seed0", "oracle")}
    none = _scenario("none")
    nominal, _ = robustness.evaluate_policies(setup, fns, none, cages=2, seed=0)
    same, _ = robustness.evaluate_policies(setup, fns, none, cages=2, seed=0, truth=growth.preset("thailand"))
    for name in fns:
        np.testing.assert_array_equal(same[name].metrics["mape"], nominal[name].metrics["mape"])
    other, plants = robustness.evaluate_policies(setup, fns, none, cages=2, seed=0, truth=growth.preset("paper"))
    assert float(plants.growth.Tmin[0]) == 24.0  # the fish's model
    assert not np.allclose(other["oracle"].metrics["final_weight"], nominal["oracle"].metrics["final_weight"])


def test_a_shielded_table_is_the_table_in_a_wide_band_and_the_fallback_in_a_narrow_one():
    """Inside a band no action leaves, the shield keeps every action of the table; in a band no action
    meets, it falls back to the fine DP every day. The fine DP itself is no row unless asked for."""
    setup = config.resolve(config.compose(TINY + ["baselines=[dp_fine]"]))
    grid, cfg = setup.static.grid, setup.static.env
    q = np.asarray(jax.random.normal(jax.random.PRNGKey(0), (2, grid.n_states, cfg.n_actions)))
    none = _scenario("none")

    def mape(band):
        fns = robustness.policies(setup, q, shield=robustness.Shield(band=band, every=7))
        outcomes, _ = robustness.evaluate_policies(setup, fns, none, cages=2, seed=0)
        return {name: o.metrics["mape"] for name, o in outcomes.items()}

    wide = mape(0.999)
    assert set(wide) == {"q_seed0", "q_seed1", "q_shield_seed0", "q_shield_seed1", "dp_fine"}
    for i in range(2):
        np.testing.assert_allclose(wide[f"q_shield_seed{i}"], wide[f"q_seed{i}"], rtol=1e-5)
    narrow = mape(1e-7)
    for i in range(2):
        np.testing.assert_allclose(narrow[f"q_shield_seed{i}"], narrow["dp_fine"], rtol=1e-4)
    assert not np.allclose(wide["q_seed0"], wide["dp_fine"], rtol=1e-2)  # the two limits differ
    no_fine = config.resolve(config.compose(TINY + ["baselines=[oracle]"]))
    fns = robustness.policies(no_fine, q, shield=robustness.Shield())
    assert set(fns) == {"q_seed0", "q_seed1", "q_shield_seed0", "q_shield_seed1", "oracle"}


def test_the_shielded_tables_are_summarised_apart():
    def row(p50):
        return {"mape": {"p50": p50, "p95": p50}, "share_within_5pct": 1.0, "total_food": {"p50": 1.0}}

    rows = {"q_seed0": row(10.0), "q_seed1": row(20.0), "q_shield_seed0": row(1.0), "q_shield_seed1": row(3.0),
            "dp_fine": row(0.5)}
    assert robustness.over_seeds(rows)["mape_p50"]["median"] == 15.0
    assert robustness.over_seeds(rows, shielded=True)["mape_p50"] == {"median": 2.0, "min": 1.0, "max": 3.0}
    assert robustness.family("q_shield_seed12") == "q_shield" and robustness.family("dp_fine") is None
