"""Physics validation of the water conditions, the reference and the stocking in config.resolve;
undefined FCR in the outputs; input paths relative to the launch directory."""

import json
import logging
import math
from pathlib import Path
from types import SimpleNamespace

import commands
import jax
import numpy as np
import pytest

from aquajax import config
from aquajax.evaluation import metrics
from aquajax.reporting import io

TINY = ["train.episodes=20", "train.seeds=2", "train.chunk=10", "output.progress=false"]


def _resolve(overrides):
    return config.resolve(config.compose(overrides))


def _warnings(caplog):
    return [r.getMessage() for r in caplog.records if r.name == "aquajax.config" and r.levelno == logging.WARNING]


@pytest.mark.parametrize(
    "overrides, match",
    [
        (["system.temperature=20"],
         r"system.temperature=20.0 C is outside the growth preset's \[Tmin, Tmax\] = \[27.64, 31.76\] C"),
        (["growth=paper", "system.temperature=41"],
         r"system.temperature=41.0 C is outside the growth preset's \[Tmin, Tmax\] = \[24, 40\] C"),
        (["system.DO=0.2"], r"system.DO=0.2 mg/l must be > the growth preset's DOmin = 0.3 mg/l"),
        (["system.DO=0.3"], r"system.DO=0.3 mg/l must be > the growth preset's DOmin = 0.3 mg/l"),
        (["system=tank", "system.DO=0.2"], r"system.DO=0.2 mg/l must be > the growth preset's DOmin"),
        (["system.UIA=2"], r"system.UIA=2.0 mg/l must be < the growth preset's UIAmax = 1.4 mg/l"),
        (["+grid={growth.Tmin: [25, 29.8]}", "+growth.overrides.Topt=30.5"],
         r"system.temperature=29.7 C is outside .* \(grid point growth.Tmin=29.8\)"),
        (["system.stocking=0"], r"system.stocking=0 is out of range; allowed: a whole number >= 1"),
        (["system.stocking=2.5"], r"system.stocking=2.5 must be a whole number"),
        (["system.allow_out_of_range=maybe"], r"system.allow_out_of_range='maybe' must be true or false"),
    ],
)
def test_out_of_range_values_fail(overrides, match):
    with pytest.raises(ValueError, match=match) as err:
        _resolve(overrides)
    assert "\n" not in str(err.value)


def test_values_inside_the_domain_pass():
    setup = _resolve(["system.temperature=27.64", "system.DO=0.31", "system.UIA=1.39"])  # the edges
    assert float(setup.params.env.forcing.T[0]) == pytest.approx(27.64)
    _resolve(["growth=authors_code", "system.DO=0.1"])  # that model ignores DO and UIA


def test_forcing_profile_out_of_range_fails(tmp_path):
    path = tmp_path / "water.csv"
    path.write_text("day,temperature,DO\n1,29,5\n99,29,5\n100,35,5\n101,29,5\n336,29,5\n")
    with pytest.raises(ValueError, match=r"system.forcing_path '.*water.csv': temperature=35 C on day 100 "
                                         r"\(1 of 336 culture days\) is outside the growth preset's "
                                         r"\[Tmin, Tmax\] = \[27.64, 31.76\] C"):
        _resolve([f"system.forcing_path={path}"])
    path.write_text("day,temperature,DO,UIA\n1,29,5,0\n335,29,5,0\n336,29,0.25,0\n")
    with pytest.raises(ValueError, match=r"DO=0.25 mg/l on day 336 .* must be > the growth preset's DOmin"):
        _resolve([f"system.forcing_path={path}"])


def test_allow_out_of_range_accepts_and_warns(tmp_path, caplog):
    with caplog.at_level(logging.WARNING, logger="aquajax.config"):
        setup = _resolve(["system.temperature=20", "system.allow_out_of_range=true"])
    assert float(setup.params.env.forcing.T[0]) == pytest.approx(20.0)
    found = [m for m in _warnings(caplog) if "system.temperature=20.0 C is outside" in m]
    assert len(found) == 1 and "accepted (system.allow_out_of_range=true)" in found[0]
    assert "\n" not in found[0]
    path = tmp_path / "water.csv"
    path.write_text("day,temperature\n1,35\n336,35\n")
    caplog.clear()
    with caplog.at_level(logging.WARNING, logger="aquajax.config"):
        _resolve([f"system.forcing_path={path}", "system.allow_out_of_range=true"])
    assert any("temperature=35 C on day 1" in m for m in _warnings(caplog))


def test_tank_forcing_uses_do_and_ignores_temperature(tmp_path, caplog):
    path = tmp_path / "water.csv"
    path.write_text("day,temperature,DO\n1,35,4\n336,35,0.8\n")  # 35 C: outside, but a tank ignores it
    with caplog.at_level(logging.WARNING, logger="aquajax.config"):
        setup = _resolve(["system=tank", f"system.forcing_path={path}"])
    DO = np.asarray(setup.params.env.forcing.DO)
    assert DO[0] == pytest.approx(4.0) and DO[-1] == pytest.approx(0.8)
    found = [m for m in _warnings(caplog) if "temperature column is ignored" in m]
    assert len(found) == 1 and "DO from its DO column" in found[0] and "water.csv" in found[0]
    path.write_text("day,DO\n1,4\n336,0.8\n")  # a tank's file needs no temperature column
    caplog.clear()
    with caplog.at_level(logging.WARNING, logger="aquajax.config"):
        setup = _resolve(["system=tank", f"system.forcing_path={path}"])
    assert float(setup.params.env.forcing.DO[-1]) == pytest.approx(0.8)
    assert not any("temperature column" in m for m in _warnings(caplog))


def test_reference_above_w_max_warns(caplog):
    with caplog.at_level(logging.WARNING, logger="aquajax.config"):
        _resolve(["mdp=tracking"])  # w_max 400; the Thailand reference ends at 433.33 g
    assert ("reference reaches 433.3 g above discretise.w_max=400 g: fish above 406.2 g share the top weight bin"
            in _warnings(caplog))
    caplog.clear()
    with caplog.at_level(logging.WARNING, logger="aquajax.config"):
        _resolve([])  # mdp=tuned: w_max 450
    assert not any("reference reaches" in m for m in _warnings(caplog))


def test_stocking_reaches_the_settings():
    assert _resolve([]).stocking == 1000
    setup = _resolve(["system=tank", "system.stocking=250"])
    assert setup.stocking == 250 and config.describe(setup)["stocking"] == 250


def test_fcr_is_nan_without_a_gain():
    fcr = jax.jit(metrics.fcr)(np.array([10.0, 10.0, 10.0]), np.array([5.0, 5.0, 5.0]),
                               np.array([15.0, 5.0, 4.0]))
    fcr = np.asarray(fcr)
    assert fcr[0] == pytest.approx(1.0) and np.isnan(fcr[1]) and np.isnan(fcr[2])  # never negative


def _fake_result(fcr):
    n = len(fcr)
    values = {m: np.linspace(1.0, 2.0, n) for m in metrics.METRICS}
    values["fcr"] = np.asarray(fcr, float)
    baseline = SimpleNamespace(metrics={m: 1.5 for m in metrics.METRICS} | {"fcr": math.nan},
                               objective=-3.0, seconds=0.5)
    return SimpleNamespace(point={}, metrics=values, episodes=np.full(n, 20), objective=-np.ones(n),
                           converged=np.zeros(n, bool), dp_agreement=None, baselines={"constant": baseline})


def test_undefined_fcr_is_null_with_a_reason():
    summary = io.metric_summary(_fake_result([math.nan, 1.02]))
    assert summary["fcr"] == {"mean": 1.02, "std": 0.0, "median": 1.02, "iqr": [1.02, 1.02], "worst": 1.02,
                              "per_seed": [None, 1.02],
                              "undefined": "final weight <= initial weight for 1 of 2 seeds"}
    assert "undefined" not in summary["mape"]  # no reason where all are defined
    json.dumps(summary, allow_nan=False)  # valid JSON: no NaN token
    none = io.metric_summary(_fake_result([math.nan, math.nan]))["fcr"]
    assert none["mean"] is None and none["std"] is None and none["median"] is None and none["iqr"] is None
    assert none["per_seed"] == [None, None]
    assert none["undefined"] == "final weight <= initial weight for 2 of 2 seeds"
    rows = io.baseline_summary(_fake_result([1.0, 1.1]))
    assert rows["constant"]["fcr"] is None
    assert rows["constant"]["fcr_undefined"] == "final weight <= initial weight"
    json.dumps(rows, allow_nan=False)


def _cli(args, cwd):
    return commands.run("aquajax.commands.train", args, cwd)


@pytest.mark.e2e
def test_cli_out_of_range_fails_in_one_line(tmp_path):
    out = tmp_path / "bad"
    proc = _cli(["system.temperature=20", "baselines=[]", f"hydra.run.dir={out}"], cwd=tmp_path)
    assert proc.returncode == 2
    assert "system.temperature=20.0 C is outside the growth preset's" in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1
    assert not out.exists()


@pytest.mark.e2e
def test_relative_reference_path_with_job_chdir(tmp_path):
    (tmp_path / "ref.csv").write_text("day,weight\n0,6\n30,40\n60,90\n")
    out = tmp_path / "run"
    proc = _cli(["reference.path=ref.csv", "hydra.job.chdir=true", *TINY, "output.figures=false",
                 "baselines=[]", "discretise.w_max=100", f"hydra.run.dir={out}"], cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    payload = json.loads((out / "metrics.json").read_text())
    assert Path(payload["settings"]["reference"]).resolve() == (tmp_path / "ref.csv").resolve()
    assert len(payload["mape"]["per_seed"]) == 2


# Every error names the key as the user typed it, the value and what is allowed, in one line, and
# comes from the schema's check before anything is built or compiled (aquajax/config/schema.py).
@pytest.mark.parametrize(
    "overrides, message",
    [
        (["train.envs_per_run=0"],  # was "train.n_envs=0 must be an integer >= 1" (the trainer's name)
         "train.envs_per_run=0 is out of range; allowed: a whole number >= 1 (envs feeding one table)"),
        (["system.n_feed=1"],  # was "feeding grid needs >= 2 levels, got 1" (no key)
         "system.n_feed=1 is out of range; allowed: a whole number >= 2 (the feeding grid needs >= 2 levels)"),
        (["train.episodes=abc"], "train.episodes='abc' must be a whole number"),
        (["train.episodes=1.5e3"], "train.episodes=1500.0 must be a whole number"),
        (["agent.alpha='0.5'"], "agent.alpha='0.5' must be a finite number"),
        (["agent.t_eps=0"], "agent.t_eps=0.0 is out of range; allowed: > 0 episodes"),
        (["reward.lam=-1"], "reward.lam=-1.0 is out of range; allowed: >= 0"),
        (["system.step_days=0"], "system.step_days=0.0 is out of range; allowed: > 0 (days of growth per decision)"),
        (["train.disturbance=yes"], "train.disturbance='yes' must be true or false"),
        (["output.figures=1"], "output.figures=1 must be true or false"),
        (["train.episode_end=never"], "train.episode_end='never' is unknown; allowed: ['fixed', 'last_bins']"),
        (["system.integrator=heun"], "system.integrator='heun' is unknown; allowed: ['euler', 'rk4']"),
        (["learner.name=sarsa"], "learner.name='sarsa' is unknown; allowed: ['double_q', 'dyna_q', "
                                 "'expected_sarsa', 'q_lambda', 'q_learning', 'ppo']"),
        (["learner=sarsa"], "learner='sarsa' is unknown; allowed: ['double_q', 'dyna_q', 'expected_sarsa', "
                            "'ppo', 'q_lambda', 'q_learning'] (conf/learner/)"),
        (["learner=q_lambda", "learner.trace_decay=1.5"], "learner.trace_decay=1.5 is out of range; allowed: [0, 1]"),
        (["learner=q_learning", "learner.planning_steps=3"],
         "learner.planning_steps=3 is not a setting of learner=q_learning; its settings: []"),
        (["mdp=tunned"], "mdp='tunned' is unknown; allowed: ['authors_code', 'literal', 'tracking', 'tuned'] "
                         "(conf/mdp/)"),
        (["+grid={train.stop_patience: [10, 2.5]}"], "grid.train.stop_patience=2.5 must be a whole number"),
        (["+grid={agent.gamma: [0.5, 1.5]}"], "grid.agent.gamma=1.5 is out of range; allowed: [0, 1]"),
        (["+grid={reward.kind: [l2, l3]}"], "grid.reward.kind='l3' is unknown; allowed: ['l2', 'l2_l1', 'l1']"),
        (["+grid={agent.alpha: 0.1}"], "grid.agent.alpha=0.1 must be a non-empty list"),
        (["system=tank", "system.n_temp=1"],
         "system.n_temp=1 is out of range for system.kind='tank'; allowed: a whole number >= 2 "
         "(the temperature grid needs >= 2 levels)"),
        (["system=tank", "system.temp_max=35"],
         "system.temp_min=29.6, system.temp_max=35: the temperature grid lies outside the growth preset's "
         "[Tmin, Tmax] = [27.64, 31.76] C"),
        (["train.max_steps=10"], "train.max_steps=10 must equal the culture period (335 steps) when "
                                 "train.episode_end=fixed (null: the culture period)"),
        (["+growth.overrides.rho=2.5"], "photoperiod factor rho=2.5 must be in [0, 2] (growth.overrides.rho=2.5)"),
        (["+growth.overrides.rho=x"], "growth.overrides.rho='x' must be a finite number"),
        (["discretise.w_min=500"], "discretise.w_min=500.0 must be < discretise.w_max=450.0 (g)"),
        (["baselines=[dp,dp]"], "baselines=['dp', 'dp'] lists a baseline twice"),
        (["baseline_options.fine_range=[1.2,1.5]"], "baseline_options.fine_range=[1.2, 1.5] is out of range; "
                                                    "allowed: a pair [low, high] with 0 < low < 1 < high"),
        (["train.seeds=2,3"], "train.seeds=2,3 is a sweep: give one value here (sweeps are for aquajax-train -m "
                              "or an experiment's hydra.sweeper.params)"),
    ],
)
def test_each_error_names_the_key_as_typed(overrides, message):
    with pytest.raises(ValueError) as err:
        _resolve(overrides)
    assert str(err.value) == message


@pytest.mark.parametrize(
    "override, start",
    [
        ("train.envs=2", "train.envs is not a setting; train has ['episodes', 'seeds', 'envs_per_run', "),
        ("train.episode=2", "train.episode is not a setting; did you mean train.episodes? train has ['episodes', "),
        ("+growth.overrides.rh=1", "growth.overrides.rh is not a growth parameter; allowed: ['m', 'n', "),
        ("+grid={discretise.dw: [10, 15]}", "grid key 'discretise.dw' is not a numeric hyperparameter; allowed: "),
        ("system.kind=pond", "system.kind='pond' is unknown; allowed: ['cage', 'tank']"),
    ],
)
def test_unknown_keys_and_names_fail_in_one_line(override, start):
    with pytest.raises(ValueError) as err:
        _resolve([override])
    assert str(err.value).startswith(start) and "\n" not in str(err.value)


def test_a_plain_dict_is_checked_the_same_way():
    """robustness resolves a run's saved config.yaml: a plain dict, checked by the same schema."""
    from omegaconf import OmegaConf

    cfg = OmegaConf.to_container(config.compose(TINY), resolve=True)
    assert config.resolve(cfg).static.n_envs == 1
    with pytest.raises(ValueError, match=r"^train.envs_per_run=0 is out of range"):
        config.resolve(dict(cfg, train=dict(cfg["train"], envs_per_run=0)))
    with pytest.raises(ValueError, match=r"^train.disturbance='yes' must be true or false$"):
        config.resolve(dict(cfg, train=dict(cfg["train"], disturbance="yes")))
    old = {k: v for k, v in cfg.items() if k not in ("learner", "disturbance")}  # a run of an older aquajax
    assert config.resolve(old).learner == "q_learning"


def test_a_sweep_is_checked_value_by_value_before_it_starts():
    config.check_overrides(["agent.alpha=0.1,0.5", "train.seeds=range(1,4)", "reward=l2,l1"])
    with pytest.raises(ValueError, match=r"^agent.alpha=2.0 is out of range; allowed: \(0, 1\]$"):
        config.check_overrides(["agent.alpha=0.1,2"])
    with pytest.raises(ValueError, match=r"^train.seeds=0 is out of range; allowed: a whole number >= 1$"):
        config.check_overrides(["train.seeds=range(0,3)"])
    with pytest.raises(ValueError, match=r"^reward='l3' is unknown"):
        config.check_overrides(["reward=choice(l2,l3)"])
    config.check_command_line(["-m", "hydra/launcher=joblib_2cores", "agent.alpha=0.1,0.5", "--cfg", "job"])
    with pytest.raises(ValueError, match=r"^agent.gamma=3.0 is out of range"):
        config.check_command_line(["-m", "agent.gamma=0.5,3"])


@pytest.mark.e2e
def test_cli_type_error_fails_in_one_line_before_hydra(tmp_path):
    out = tmp_path / "bad"
    for args in (["train.envs_per_run=0"], ["train.episodes=abc"], ["-m", "agent.alpha=0.1,2"]):
        proc = _cli([*args, f"hydra.run.dir={out}", f"hydra.sweep.dir={out}"], cwd=tmp_path)
        assert proc.returncode == 2, proc.stderr
        assert proc.stderr.startswith("aquajax-train: error: ") and len(proc.stderr.strip().splitlines()) == 1
        assert not out.exists()
