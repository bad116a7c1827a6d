import json
import logging
from pathlib import Path

import commands
import numpy as np
import pytest

from aquajax import config, learners
from aquajax.baselines import suite
from aquajax.commands import train as cli

TINY = ["train.episodes=20", "train.seeds=2", "train.chunk=10", "output.progress=false"]
NO_BASELINES = ["baselines=[]"]


def _compose(overrides):
    return config.compose(overrides)


@pytest.mark.parametrize("system", ["cage", "tank"])
@pytest.mark.parametrize("growth", ["paper", "thailand", "authors_code"])
@pytest.mark.parametrize("reward", ["l2", "l2_l1", "l1"])
def test_configs_compose_and_resolve(system, growth, reward):
    cfg = _compose([f"system={system}", f"growth={growth}", f"reward={reward}", "mdp=tracking"])
    setup = config.resolve(cfg)
    assert setup.static.env.system == system
    assert setup.reward == reward
    assert setup.static.env.n_actions == (6 if system == "cage" else 49)
    assert setup.static.grid.n_states == 41 * 48  # dw 10 g over [6.24, 400], dt 7 over 335 days
    assert setup.params.env.growth.Topt == (33.0 if growth == "paper" else 29.7)


@pytest.mark.parametrize("system", ["cage", "tank"])
def test_mdp_presets(system):
    literal = config.resolve(_compose([f"system={system}", "mdp=literal"]))
    assert literal.static.env.reward_timing == "current"
    assert float(literal.params.agent.gamma) == pytest.approx(0.8)
    assert float(literal.params.env.lam) == pytest.approx(0.5)
    assert float(literal.params.agent.stop_patience) == 1 and literal.mdp == "literal"
    tracking = config.resolve(_compose([f"system={system}", "mdp=tracking"]))
    assert tracking.mdp == "tracking" and tracking.static.env.reward_timing == "next"
    assert tracking.static.grid.n_wbins == 41 and float(tracking.params.agent.t_eps) == 6000.0
    tuned = config.resolve(_compose([f"system={system}"]))  # the default: tracking, tuned
    assert tuned.mdp == "tuned" and tuned.static.env.reward_timing == "next"
    assert float(tuned.params.env.lam) == pytest.approx(0.1) and float(tuned.params.agent.gamma) == 1.0
    assert tuned.static.grid.n_wbins == 46  # the weight grid covers the reference (to 450 g)
    assert tuned.static.env.n_feed == (11 if system == "cage" else 7)
    assert float(tuned.params.agent.t_eps) == (1000.0 if system == "cage" else 1500.0)
    code = config.resolve(_compose([f"system={system}", "mdp=authors_code"]))
    assert float(code.params.env.step_days) == 7.0
    assert float(code.params.env.growth.h) == 1.0 and float(code.params.env.growth.apply_do_uia) == 0.0
    assert code.static.episode_end == "last_bins" and code.static.env.reward_timing == "previous"
    assert code.static.grid.dt == 10
    factor = 0.7 if system == "cage" else 1.2
    assert float(code.params.agent.stop_patience) == np.ceil(factor * code.static.grid.n_states)
    assert float(code.params.agent.t_eps) == (500.0 if system == "cage" else 200.0)
    if system == "tank":
        temps = np.asarray(code.params.env.temperatures)
        np.testing.assert_allclose(temps[[0, -1]], [29.64, 30.76], rtol=1e-6)
    # Command-line values still win over the preset.
    again = config.resolve(_compose([f"system={system}", "mdp=authors_code", "agent.gamma=0.9"]))
    assert float(again.params.agent.gamma) == pytest.approx(0.9)


def test_documented_overrides_reach_the_settings():
    cfg = _compose(["agent.alpha=0.3", "agent.gamma=0.95", "agent.eps0=0.5", "agent.t_eps=100",
                    "reward.lam=0.2", "discretise.dw=15", "discretise.dt=10", "train.episodes=77",
                    "train.seeds=3", "train.envs_per_run=4", "seed=5"])
    s = config.resolve(cfg)
    a = s.params.agent
    assert (float(a.alpha), float(a.gamma), float(a.eps0), float(a.t_eps)) == pytest.approx(
        (0.3, 0.95, 0.5, 100.0))
    assert float(s.params.env.lam) == pytest.approx(0.2)
    assert (s.static.grid.dw, s.static.grid.dt, s.static.episodes, s.static.n_envs) == (15.0, 10, 77, 4)
    assert (s.seeds, s.seed) == (3, 5)


def test_grid_over_growth_coefficients():
    setup = config.resolve(_compose(TINY + ["+grid={growth.rho: [0.9, 1.1], growth.kmin: [0.001]}"]))
    params, _, points = config.batch(setup)
    assert len(points) == 2
    np.testing.assert_allclose(params.env.growth.rho, [0.9, 0.9, 1.1, 1.1], rtol=1e-6)
    np.testing.assert_allclose(params.env.growth.kmin, 0.001, rtol=1e-6)
    with pytest.raises(ValueError, match="rho=2.5"):
        config.resolve(_compose(TINY + ["+grid={growth.rho: [2.5]}"]))


def test_grid_over_reward_kinds():
    setup = config.resolve(_compose(TINY + ["+grid={reward.kind: [l2, l2_l1, l1]}"]))
    params, _, points = config.batch(setup)
    assert [p["reward.kind"] for p in points] == ["l2", "l2_l1", "l1"]
    np.testing.assert_array_equal(params.env.reward_weights[::2],
                                  [[1, 0, 1, 0], [1, 0, 0, 1], [0, 1, 0, 1]])
    with pytest.raises(ValueError, match="grid.reward.kind='l3' is unknown"):
        config.resolve(_compose(TINY + ["+grid={reward.kind: [l2, l3]}"]))


def test_grid_batches_points_and_seeds():
    cfg = _compose(TINY + ["+grid={agent.alpha: [0.1, 0.5], agent.gamma: [0.5, 0.7, 1.0]}"])
    setup = config.resolve(cfg)
    params, keys, points = config.batch(setup)
    assert len(points) == 6 and keys.shape[0] == 12
    np.testing.assert_allclose(params.agent.alpha[::2], [0.1] * 3 + [0.5] * 3)
    np.testing.assert_allclose(params.agent.gamma[::2], [0.5, 0.7, 1.0] * 2)
    np.testing.assert_array_equal(keys[0], keys[2])  # seed i shares its key across points


@pytest.mark.parametrize(
    "override, match",
    [
        ("agent.alpha=2", r"agent.alpha=2.0 is out of range"),
        ("discretise.dw=-1", "discretise.dw=-1.0"),
        ("system.n_feed=1", "needs >= 2 levels"),
        ("system.feed_max=1.5", "0 < low < high <= 1"),
        ("train.episodes=0", "train.episodes=0"),
        ("train.stop_patience=-2", "train.stop_patience=-2"),
        ("evaluate.harvest_at_last_bins=3", "must be true or false"),
        ("+grid={train.stop_patience: [10, 2.5]}", "grid.train.stop_patience=2.5 must be a whole number"),
        ("train.episode_end=never", "train.episode_end='never' is unknown"),
        ("+grid={agent.gamma: [0.5, 1.5]}", "agent.gamma=1.5"),
        ("+grid={discretise.dw: [10, 15]}", "not a numeric hyperparameter"),
        ("reference.path=/nonexistent.csv", "does not exist"),
    ],
)
def test_bad_config_values(override, match):
    with pytest.raises(ValueError, match=match):
        config.resolve(_compose([override]))


def test_forcing_profile_from_csv(tmp_path):
    path = tmp_path / "water.csv"
    path.write_text("day,temperature,DO\n1,28.0,5.0\n336,31.0,0.65\n")
    setup = config.resolve(_compose([f"system.forcing_path={path}"]))
    T, DO = np.asarray(setup.params.env.forcing.T), np.asarray(setup.params.env.forcing.DO)
    assert T.shape == (336,) and T[0] == pytest.approx(28.0) and T[-1] == pytest.approx(31.0)
    assert DO[-1] == pytest.approx(0.65)
    assert np.all(np.asarray(setup.params.env.forcing.UIA) == 0.0)
    path.write_text("day,temp\n1,28\n")
    with pytest.raises(ValueError, match="no column 'temperature'"):
        config.resolve(_compose([f"system.forcing_path={path}"]))
    path.write_text("day,temperature,DO\n1,28,-1\n")
    with pytest.raises(ValueError, match=r"line 2: DO=-1 mg/l is outside the physical range \[0, 30\] mg/l"):
        config.resolve(_compose([f"system.forcing_path={path}"]))


def test_tank_temperature_grid_outside_preset():
    with pytest.raises(ValueError, match="outside the growth preset"):
        config.resolve(_compose(["system=tank", "system.temp_max=35"]))


def _cli(args, cwd):
    return commands.run("aquajax.commands.train", args, cwd)


def _train(overrides, outdir):
    """In process, what ``aquajax-train`` runs inside Hydra: resolve, train, evaluate, write ``outdir``."""
    return cli.train_from_config(config.compose(overrides), outdir)


# Each check below runs twice: on a subprocess of aquajax-train (e2e, make test-all) and on its
# in-process twin through cli.train_from_config (make test).
REF_CSV = "day,weight\n0,6\n30,40\n60,90\n"
EVERY_OUTPUT = ["discretise.w_max=100"]
SHORT = ["reference.last_day=41", "discretise.w_max=60", "output.figures=false"]


def _check_every_output(out, console, first="oracle"):
    """Every output file of a run whose first baseline is ``first``, and its console summary."""
    for name in ("metrics.json", "q_tables.npz", "schedule.csv", "growth.png", "policy_improvement.png",
                 "baselines.json", "baselines_schedule.csv"):
        assert (out / name).is_file(), name
    metrics = json.loads((out / "metrics.json").read_text())
    for name in ("mape", "mae", "rmse", "total_food", "final_weight", "fcr", "episodes"):
        assert set(metrics[name]) == {"mean", "std", "median", "iqr", "worst", "per_seed"}
        seeds = metrics[name]["per_seed"]
        assert len(seeds) == 2
        assert np.isclose(metrics[name]["mean"], np.mean(seeds))
        assert np.isclose(metrics[name]["median"], np.median(seeds)) and np.isclose(metrics[name]["worst"], max(seeds))
        assert np.allclose(metrics[name]["iqr"], np.percentile(seeds, [25, 75]))
    lines = (out / "schedule.csv").read_text().splitlines()
    assert lines[0].startswith("day,reference_weight_g,weight_g,feeding_level")
    assert len(lines) == 1 + 61  # days 0..60
    tables = np.load(out / "q_tables.npz")
    assert tables["q"].shape[0] == 2
    assert tables["policy_changes"].shape == (2, 20)
    assert "outputs in" in console
    learner = learners.label(config.compose([]).learner.name)  # the default learner's console name
    assert suite.LABELS[first] in console and f"{learner} (2 seeds)" in console
    assert "[aquajax] MAPE " in console and ".:" not in console  # one run: no directory label
    assert "Table 4" not in console  # a run on the user's own curve is set beside no paper row
    header = (out / "baselines_schedule.csv").read_text().splitlines()[0].split(",")
    assert header[:5] == ["day", "reference_weight_g", f"{first}_weight_g", f"{first}_feeding_level",
                          f"{first}_temperature_C"]


def _check_baselines_json(out):
    payload = json.loads((out / "baselines.json").read_text())
    assert list(payload["baselines"]) == ["oracle", "mpc", "dp", "table_search", "dp_fine", "farm_table", "constant",
                                          "feedback", "inverse", "inverse_continuous"]
    fields = {"mape", "mape_ref", "mae", "rmse", "total_food", "final_weight", "fcr", "objective", "seconds"}
    for name, row in payload["baselines"].items():
        assert set(row) == fields, name
        assert all(np.isfinite(v) for v in row.values()), name
    assert set(payload["learner_mean"]) == fields - {"seconds"}
    assert 0 <= payload["dp_agreement_mean"] <= 1
    oracle = payload["baselines"]["oracle"]["objective"]
    assert all(row["objective"] <= oracle + 1e-4 * abs(oracle) for row in payload["baselines"].values())
    metrics = json.loads((out / "metrics.json").read_text())
    assert len(metrics["objective"]["per_seed"]) == 2 and len(metrics["dp_agreement"]["per_seed"]) == 2


def _check_switched_off(out, none, names=("oracle", "farm_table")):
    payload = json.loads((out / "baselines.json").read_text())
    assert list(payload["baselines"]) == list(names)
    assert "dp_agreement_mean" not in payload
    assert "dp_agreement" not in json.loads((out / "metrics.json").read_text())
    if none is not None:
        assert not (none / "baselines.json").exists() and not (none / "baselines_schedule.csv").exists()


@pytest.mark.e2e
def test_cli_end_to_end_writes_every_output(tmp_path):
    ref = tmp_path / "ref.csv"
    ref.write_text(REF_CSV)
    out = tmp_path / "run"
    proc = _cli(TINY + EVERY_OUTPUT + [f"hydra.run.dir={out}", f"reference.path={ref}"], cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    _check_every_output(out, proc.stdout)


def test_a_run_writes_every_output(tmp_path, caplog):
    """In process, with the farm table alone (a solver baseline compiles for 10 s or more; every
    baseline's fields are checked end to end: test_baselines_json_has_every_promised_field)."""
    ref = tmp_path / "ref.csv"
    ref.write_text(REF_CSV)
    caplog.set_level(logging.INFO, logger="aquajax")
    _train(TINY + EVERY_OUTPUT + [f"reference.path={ref}", "baselines=[farm_table]"], tmp_path / "run")
    _check_every_output(tmp_path / "run", caplog.text, first="farm_table")
    _check_switched_off(tmp_path / "run", None, names=["farm_table"])


@pytest.mark.e2e
@pytest.mark.parametrize("system", ["cage", "tank"])
def test_baselines_json_has_every_promised_field(tmp_path, system):
    out = tmp_path / "run"
    proc = _cli(TINY + SHORT + [f"system={system}", f"hydra.run.dir={out}"], cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    _check_baselines_json(out)


@pytest.mark.e2e
def test_a_baseline_switched_off_is_absent(tmp_path):
    out, none = tmp_path / "run", tmp_path / "none"
    proc = _cli(TINY + SHORT + [f"hydra.run.dir={out}", "baselines=[oracle,farm_table]"], cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    proc = _cli(TINY + NO_BASELINES + SHORT + [f"hydra.run.dir={none}"], cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    _check_switched_off(out, none)


def test_bad_input_fails_before_writing_anything(tmp_path):
    out = tmp_path / "bad"
    with pytest.raises(ValueError, match=r"agent.gamma=3.0 is out of range"):
        _train(["agent.gamma=3"], out)
    assert not out.exists()


@pytest.mark.e2e
def test_cli_bad_input_fails_cleanly(tmp_path):
    out = tmp_path / "bad"
    proc = _cli(["agent.gamma=3", f"hydra.run.dir={out}"], cwd=tmp_path)
    assert proc.returncode == 2
    assert "agent.gamma=3.0 is out of range" in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1
    assert not out.exists()  # no partial output


@pytest.mark.e2e
def test_cli_runs_from_any_directory_and_sweeps(tmp_path):
    proc = _cli(["-m", *TINY, *NO_BASELINES, "train.episodes=10", "reward=l2,l1", "output.figures=false",
                 f"hydra.sweep.dir={tmp_path / 'sweep'}"], cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    for job in ("0", "1"):
        assert (tmp_path / "sweep" / job / "metrics.json").is_file()
    assert Path(tmp_path / "sweep" / "multirun.yaml").is_file()


@pytest.mark.e2e
def test_a_run_in_the_default_place_links_latest_and_prints_the_next_commands(tmp_path):
    proc = _cli([*TINY, *NO_BASELINES, "train.episodes=10", "output.figures=false"], cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    latest = tmp_path / "outputs" / "latest"
    assert latest.is_symlink() and (latest / "metrics.json").is_file()
    said = proc.stdout + proc.stderr
    nexts = said[said.index("[aquajax] next:"):].splitlines()[1:4]
    assert [line.split()[0] for line in nexts] == ["aquajax-advise", "aquajax-report", "aquajax-robustness"]
    advise = nexts[0].split("#")[0].split()  # the printed line, as pasted into the shell
    run = commands.run(f"aquajax.commands.{advise[0].removeprefix('aquajax-')}", advise[1:], tmp_path)
    assert run.returncode == 0, run.stderr
    assert run.stdout.startswith("[aquajax] feed today (day ")


@pytest.mark.e2e
def test_cli_sweep_with_the_joblib_launcher_preset(tmp_path):
    proc = _cli(["-m", "hydra/launcher=joblib_2cores", *TINY, *NO_BASELINES, "train.episodes=10", "agent.alpha=0.1,0.5",
                 "output.figures=false", f"hydra.sweep.dir={tmp_path / 'sweep'}"], cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    alphas = sorted(json.loads((tmp_path / "sweep" / job / "metrics.json").read_text())["settings"]["agent"]["alpha"]
                    for job in ("0", "1"))
    assert alphas == pytest.approx([0.1, 0.5])


# The console summary of a run (in process, no training: write_outputs' index as it gives it).
def _index_row(where, point=None, versus_paper=None):
    return {"dir": where, "point": point or {}, "mape_mean": 4.2, "mape_std": 1.5, "mape_median": 3.9,
            "mape_iqr": [3.5, 4.4], "mape_worst": 9.8, "episodes_mean": 20.0, "versus_paper": versus_paper}


SUMMARY = ("MAPE 4.20 +- 1.50 % (mean +- std over 2 seeds), median 3.90 % (IQR 3.50-4.40), worst 9.80 %, "
           "episodes 20")


def test_console_summary_labels_grid_points_by_their_directory():
    lines = cli.summary_lines([_index_row("point_000", {"agent.alpha": 0.1}),
                               _index_row("point_001", {"agent.alpha": 0.5})], seeds=2)
    assert lines == [f"[aquajax] point_000: {SUMMARY}  {{'agent.alpha': 0.1}}",
                     f"[aquajax] point_001: {SUMMARY}  {{'agent.alpha': 0.5}}"]
    assert cli.summary_lines([_index_row(".")], seeds=2) == [f"[aquajax] {SUMMARY}"]


@pytest.mark.parametrize("overrides, paper_row", [
    (["+experiment=paper_fig6_tank"], "paper Table 4 (dw 10, dt 7, reward l2): MAPE % 4.86"),
    (["+experiment=paper_fig6_tank", "mdp=tracking", "reward=l1"], "paper Table 4 (dw 10, dt 7, reward l1)"),
    (["+experiment=paper_fig5_cage"], "no numbers for its cage experiment"),
    (["system=tank"], None),  # a tank run of no paper experiment
    ([], None),  # the default cage run
])
def test_only_a_paper_experiment_is_set_beside_a_paper_row(overrides, paper_row):
    from aquajax.reporting import report

    settings = config.describe(config.resolve(_compose(overrides)))
    summary = {c: {"mean": 5.0} for c in report.COLUMNS}
    line = report.paper_comparison(settings, summary)
    lines = cli.summary_lines([_index_row(".", versus_paper=line)], seeds=10)
    if paper_row is None:
        assert line is None and len(lines) == 1
    else:
        assert paper_row in lines[-1] and len(lines) == 2
