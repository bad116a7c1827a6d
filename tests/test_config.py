"""The configuration's schema (aquajax/config/schema.py): typed keys in Hydra's ConfigStore, the grid keys
derived from it, sweeps expanded by Hydra's own override parser, the learner group."""

import dataclasses
import shutil

import pytest
from omegaconf import OmegaConf

from aquajax import config, learners
from aquajax.baselines import suite
from aquajax.config import schema
from aquajax.experiment import study
from aquajax.sim import disturbance, env
from aquajax.training import train


@pytest.fixture
def conf(tmp_path, monkeypatch):
    """A copy of conf/ that config.compose and study.expand read instead (add an experiment to it)."""
    copy = tmp_path / "conf"
    shutil.copytree(config.conf_dir(), copy)
    for where in (config, config.setups):  # the package's name for it and the module's own
        monkeypatch.setattr(where, "conf_dir", lambda: copy)
    return copy


def test_the_composed_config_is_the_schema():
    cfg = config.compose([])
    assert OmegaConf.get_type(cfg) is schema.Config and OmegaConf.get_type(cfg.train) is schema.TrainConfig
    for key, _, _ in schema.leaves():  # every setting is a key users know, in conf/
        assert OmegaConf.select(cfg, key, default="absent") != "absent", key


def test_schema_defaults_are_the_default_configuration_without_its_mdp_preset():
    """A key a configuration leaves out (a run directory of an older aquajax) takes its default."""
    plain = OmegaConf.to_container(config.compose(["~mdp"]), resolve=True)
    assert OmegaConf.to_container(OmegaConf.structured(schema.Config)) == plain


def test_a_wrong_type_in_a_config_file_fails_when_composed(conf):
    (conf / "experiment" / "bad_type.yaml").write_text("# @package _global_\ntrain:\n  episodes: many\n")
    with pytest.raises(Exception, match="could not be converted to Integer"):
        config.compose(["+experiment=bad_type"])
    (conf / "experiment" / "bad_key.yaml").write_text("# @package _global_\ntrain:\n  episode: 10\n")
    with pytest.raises(Exception, match="Key 'episode' not in 'TrainConfig'"):
        config.compose(["+experiment=bad_key"])


def test_grid_keys_are_derived_from_the_schema():
    assert config.GRID_KEYS == schema.grid_keys()
    assert set(config.GRID_KEYS) == {
        "agent.alpha", "agent.gamma", "agent.eps0", "agent.t_eps", "agent.q_init", "agent.q_init_max_feed",
        "train.stop_patience", "reward.lam", "reward.kind", "system.step_days", "learner.trace_decay"}
    for key, (group, name) in config.GRID_KEYS.items():  # a leaf of train.TrainParams
        if name.startswith("learner."):  # a learner's per-run setting, a leaf of AgentParams.learner
            assert learners.declared()[name[len("learner."):]].per_run, key
            continue
        assert name in {"agent": train.AgentParams, "env": env.EnvParams}[group]._fields, key
    setup = config.resolve(config.compose(["+grid={system.step_days: [1, 2], growth.rho: [0.9]}"]))
    params, _, points = config.batch(setup)
    assert [p["system.step_days"] for p in points] == [1.0, 2.0]
    assert float(params.env.step_days[-1]) == 2.0 and float(params.env.growth.rho[0]) == pytest.approx(0.9)


def test_names_the_schema_is_given_are_their_modules():
    assert schema.DEFAULT_BASELINES == list(suite.NAMES)
    fields = [f.name for f in dataclasses.fields(schema.DisturbanceConfig)]
    assert fields == list(disturbance.Scenario._fields)
    assert disturbance.from_config(dataclasses.asdict(schema.DisturbanceConfig())) == disturbance.NONE
    assert config.names()["learner"] == tuple(learners.NAMES) + learners.DEEP
    assert config.groups()["learner"] == sorted(learners.NAMES + learners.DEEP)  # one config file per learner


def test_the_learner_group_reaches_the_setup():
    cfg = config.compose(["learner=q_learning"])
    assert cfg.learner.name == "q_learning"
    setup = config.resolve(cfg)
    assert setup.learner == "q_learning" and setup.static.learner == "q_learning"
    assert config.describe(setup)["learner"] == "q_learning"


@pytest.mark.slow  # 11 s: make test-all
def test_experiments_and_presets_still_compose():
    for experiment in config.groups()["experiment"]:
        for mdp in config.groups()["mdp"]:
            cfg = config.compose([f"+experiment={experiment}", f"mdp={mdp}"])
            assert cfg.experiment == experiment and cfg.mdp_name == mdp
    assert config.compose(["+experiment=paper_table5"]).grid == {"agent.alpha": [0.1, 0.5],
                                                                 "agent.gamma": [0.1, 0.5, 0.7, 1.0]}


def test_sweep_jobs_take_hydras_grammar():
    jobs = config.sweep_jobs({"discretise.dw": "10,15", "discretise.dt": "range(7,11,3)"}, ["mdp=tracking"])
    assert jobs == [["mdp=tracking", "discretise.dw=10", "discretise.dt=7"],
                    ["mdp=tracking", "discretise.dw=10", "discretise.dt=10"],
                    ["mdp=tracking", "discretise.dw=15", "discretise.dt=7"],
                    ["mdp=tracking", "discretise.dw=15", "discretise.dt=10"]]
    jobs = config.sweep_jobs({"agent.alpha": "choice(0.1, 0.5)", "reward.kind": "l2"}, [])
    assert jobs == [["agent.alpha=0.1", "reward.kind=l2"], ["agent.alpha=0.5", "reward.kind=l2"]]
    # As with aquajax-train -m, a value given for every job replaces the sweep's values of that key.
    assert config.sweep_jobs({"discretise.dw": "10,15"}, ["discretise.dw=15"]) == [["discretise.dw=15"]]
    assert config.sweep_jobs({}, ["reward=l2,l1"]) == [["reward=l2"], ["reward=l1"]]
    with pytest.raises(ValueError, match="an interval sweeps no values"):
        config.sweep_jobs({"agent.alpha": "interval(0.1, 0.5)"}, [])


def test_study_expands_an_experiment_that_sweeps_with_range_and_choice(conf):
    (conf / "experiment" / "swept.yaml").write_text(
        "# @package _global_\ndefaults:\n  - override /system: tank\nexperiment: swept\n"
        "hydra:\n  sweeper:\n    params:\n      discretise.dt: range(7,11,3)\n"
        "      agent.alpha: choice(0.1, 0.5)\n  sweep:\n    subdir: dt${discretise.dt}_a${agent.alpha}\n")
    jobs = study.expand("swept", "tracking", ["train.seeds=2"])
    assert [sub for _, sub in jobs] == ["dt7_a0.1", "dt7_a0.5", "dt10_a0.1", "dt10_a0.5"]
    assert jobs[1][0] == ["+experiment=swept", "mdp=tracking", "train.seeds=2", "discretise.dt=7",
                          "agent.alpha=0.5"]
    setup = config.resolve(config.compose(jobs[3][0]))
    assert setup.static.grid.dt == 10 and float(setup.params.agent.alpha) == pytest.approx(0.5)
    pinned = study.expand("swept", "tracking", ["discretise.dt=10"])  # pins the swept dt
    assert [sub for _, sub in pinned] == ["dt10_a0.1", "dt10_a0.5"]
    with pytest.raises(ValueError, match=r"^train.seeds=2,3 is a sweep: give one value here"):
        study.expand("swept", "tracking", ["train.seeds=2,3"])
    with pytest.raises(ValueError, match=r"^train.envs_per_run=0 is out of range"):
        study.expand("swept", "tracking", ["train.envs_per_run=0"])


def test_a_scenario_is_composed_like_the_disturbance_group():
    oxygen = config.scenario("oxygen")
    assert oxygen == disturbance.from_config(config.compose(["disturbance=oxygen"]).disturbance)
    assert config.scenario("oxygen", {"do_low": 0.2}) == oxygen._replace(do_low=0.2)
    with pytest.raises(ValueError, match=r"^disturbance='sun' is unknown; allowed: \['none', "):
        config.scenario("sun")
    with pytest.raises(ValueError, match=r"^disturbance.do_low=-1.0 is outside the allowed range"):
        config.scenario("oxygen", {"do_low": -1.0})


@pytest.mark.parametrize("setting", ["train.episodes=200", "train.chunk=50", "agent.alpha=0.2", "train.stop_on=plan"])
def test_a_deep_learner_refuses_what_only_the_tables_read(setting):
    with pytest.raises(ValueError, match=f"^{setting.split('=')[0]}=.*learner=ppo does not read it"):
        config.compose(["learner=ppo", setting])
    config.compose(["learner=q_learning", setting])  # a table reads it
    assert config.compose(["learner=ppo", "train.seeds=2"]).train.seeds == 2  # every learner reads seeds


def test_config_yaml_writes_the_schemas_defaults_and_no_other():
    """conf/config.yaml lists every key with its comment; its values are the schema's defaults (the
    schema, and the modules it reads them from, hold them), so the two cannot drift apart."""
    import yaml
    from omegaconf import OmegaConf

    written = yaml.safe_load((config.conf_dir() / "config.yaml").read_text())
    defaults = OmegaConf.to_container(OmegaConf.structured(schema.Config))
    differ = []

    def walk(value, default, key):
        if isinstance(value, dict) and isinstance(default, dict) and value:
            for k, v in value.items():
                walk(v, default.get(k, "<not in the schema>"), f"{key}.{k}" if key else k)
        elif value != default:
            differ.append(f"{key}: config.yaml {value!r}, schema {default!r}")

    walk({k: v for k, v in written.items() if k not in ("defaults", "hydra")}, defaults, "")
    assert differ == []
