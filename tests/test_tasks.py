"""Versioned tasks: each task's content is held against its version (a change needs a new version
and a new hash here), and the leaderboard computes a cell once per task version."""

import json

import numpy as np
import pytest

from aquajax import config
from aquajax.commands import leaderboard as leaderboard_command
from aquajax.experiment import tasks
from aquajax.reporting import launch, leaderboard

# name: (version, content hash). Changing a task (conf/task/<name>.yaml) without raising its
# version fails here; with a new version, put the version and tasks.content_hash's value here.
VERSIONS = {
    "cage": (1, "e5cd577621b534b9"),
    "cage_disturbed": (1, "78a805f0aa393dae"),
    "cage_seasonal": (1, "7523c106c354de59"),
    "farm_monthly": (1, "a7ff0489d23c92b9"),
    "farm_truth_bioenergetics": (1, "e6f8dbb856d3e1fe"),
    "farm_truth_yang": (1, "7861c72ffabb2e30"),
    "farm_weekly": (1, "f6e05b827ceb9f4f"),
    "tank": (1, "e56c71782fb42558"),
}
TINY_CAGE = ("reference.last_day=57", "discretise.w_max=80")  # 57 days, weights to 80 g: small tables


def test_every_task_is_held_to_its_version():
    assert set(tasks.names()) == set(VERSIONS)
    for name, (version, digest) in VERSIONS.items():
        task = tasks.load(name)
        assert (task.version, tasks.content_hash(task)) == (version, digest), (
            f"conf/task/{name}.yaml changed: raise its version and record its new hash here")


def test_the_hash_sees_every_part_of_a_task_but_the_version():
    task = tasks.load("cage")
    for changed in (task._replace(train=("system=tank",)), task._replace(description="x"),
                    task._replace(judge=dict(task.judge, cages=2))):
        assert tasks.content_hash(changed) != tasks.content_hash(task)
    assert tasks.content_hash(task._replace(version=9)) == tasks.content_hash(task)


def test_the_benchmark_tasks_are_there():
    """The cage and tank tasks, disturbed and seasonal cages, weekly and monthly farms, and farms
    whose fish are not the planner's model, both ways."""
    judged = {name: tasks.load(name).judge for name in tasks.names()}
    assert judged["cage_disturbed"]["disturbance"] == "all" and judged["farm_monthly"]["every"] == 28
    assert judged["farm_truth_bioenergetics"]["truth"] == "tilapia_fb4"
    assert judged["farm_truth_yang"]["truth"] == "thailand" and "growth=tilapia_fb4" in tasks.load(
        "farm_truth_yang").train
    with pytest.raises(ValueError, match=r"task='mars' is unknown; allowed: \['cage'"):
        tasks.load("mars")


def test_a_cell_is_computed_once_per_task_version(tmp_path, monkeypatch):
    task = tasks.load("cage")._replace(train=TINY_CAGE)
    monkeypatch.setattr(tasks, "load", lambda name: task)
    settings = leaderboard.Settings(seeds=2, episodes=200)
    wanted = ("q_learning", "q_learning+shield", "inverse")
    first = leaderboard.compute(task, wanted, tmp_path, settings, log=lambda _: None)
    assert set(first) == set(wanted)
    assert first["inverse"]["mape"]["p50"] < first["q_learning"]["mape"]["p50"]
    assert first["q_learning"]["systems"] == 2  # two seeds' tables on the nominal cage
    calls = []
    again = leaderboard.compute(task, wanted, tmp_path, settings, log=calls.append)
    assert again == first and calls == []  # read back, nothing trained
    newer = task._replace(version=2)
    leaderboard.compute(newer, ("inverse",), tmp_path, settings, log=calls.append)
    assert calls and leaderboard.cell_path(tmp_path, newer, "inverse").is_file()
    board = leaderboard.markdown({"cage": first})
    assert "| inverse | " in board and board.index("| inverse |") < board.index("| q_learning |")
    cell = json.loads(leaderboard.cell_path(tmp_path, task, "q_learning").read_text())
    assert cell["key"]["task_version"] == 1 and cell["key"]["task_hash"] == tasks.content_hash(task)


@pytest.mark.slow  # a tiny table trained twice, three seasons of 4 farms replanned and learning: make test-all
def test_a_tabular_learner_has_seasonal_cells_on_farms_judged_on_the_same_season(tmp_path):
    """On farms the replanned and the learning tables are cells of their own (not on cages); the
    tables' cell is the same whether those are computed with it (three seasons) or not (one)."""
    task = tasks.load("farm_weekly")
    task = task._replace(train=TINY_CAGE, judge={**task.judge, "farms": 4})
    assert "q_learning+replan" not in leaderboard.policies(tasks.load("cage"))
    settings = leaderboard.Settings(seeds=2, episodes=200, mpc_systems=1)
    wanted = ("q_learning", "q_learning+replan", "q_learning+replan+shield", "q_learning+online",
              "q_learning+dyna+shield")
    assert set(wanted) <= set(leaderboard.policies(task))
    together = leaderboard.compute(task, wanted, tmp_path / "a", settings, log=lambda _: None)
    alone = leaderboard.compute(task, ("q_learning",), tmp_path / "b", settings, log=lambda _: None)
    assert together["q_learning"]["mape"] == alone["q_learning"]["mape"]
    for policy in wanted:
        assert together[policy]["systems"] == 4 and np.isfinite(together[policy]["mape"]["p50"]), policy


def test_bad_leaderboard_settings_are_one_line_errors(capsys):
    with pytest.raises(SystemExit):
        leaderboard_command.main(["tasks=mars"])
    assert "tasks" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        leaderboard_command.main(["tasks=cage", "policies=psychic"])
    err = capsys.readouterr().err.strip()
    assert err.startswith("aquajax-leaderboard: error: policies=psychic: not a policy of task cage") and "\n" not in err


TINY_PPO = (*TINY_CAGE, "learner.chunks=2", "learner.rejax.total_timesteps=2048",
            "learner.rejax.num_envs=8", "learner.rejax.num_steps=32", "learner.rejax.num_minibatches=4",
            "learner.rejax.num_epochs=2")


@pytest.mark.slow  # a tiny PPO trained twice (cages, farms), its networks judged alone and shielded: make test-all
def test_the_deep_learner_has_cells_alone_and_shielded(tmp_path):
    settings = leaderboard.Settings(seeds=2, mpc_systems=1)
    for name, systems in (("cage", 2), ("farm_weekly", 4)):
        task = tasks.load(name)
        task = task._replace(train=TINY_PPO, judge={**task.judge, "farms": 4} if systems == 4 else task.judge)
        assert {"ppo", "ppo+shield"} <= set(leaderboard.policies(task))
        cells = leaderboard.compute(task, ("ppo", "ppo+shield"), tmp_path, settings, log=lambda _: None)
        for policy in ("ppo", "ppo+shield"):
            assert cells[policy]["systems"] == systems  # both seeds' networks on every system
            assert all(np.isfinite(v) for v in cells[policy]["mape"].values()), (name, policy)


# The cells as jobs of a Hydra launcher (aquajax.reporting.launch).


def test_missing_cells_are_grouped_into_jobs_a_learner_or_the_yardsticks_each(tmp_path):
    task = tasks.load("farm_weekly")
    settings = leaderboard.Settings(seeds=2)
    wanted = ("inverse", "q_learning+replan", "ppo", "mpc", "q_learning", "double_q+shield")
    assert leaderboard.jobs(task, wanted, tmp_path, settings) == (
        ("double_q+shield",), ("q_learning", "q_learning+replan"), ("ppo",), ("mpc", "inverse"))
    written = leaderboard.cell_path(tmp_path, task, "ppo")
    written.parent.mkdir(parents=True)
    written.write_text(json.dumps({"key": leaderboard._key(task, settings)}))
    assert ("ppo",) not in leaderboard.jobs(task, wanted, tmp_path, settings)
    assert ("ppo",) in leaderboard.jobs(task, wanted, tmp_path, settings._replace(seeds=3))  # another key


@pytest.mark.slow  # two yardsticks compiled twice (10-20 s): make test-all
def test_a_planned_job_writes_the_cells_a_call_without_launcher_writes(tmp_path):
    task = tasks.load("cage")._replace(train=TINY_CAGE)
    settings = leaderboard.Settings(seeds=1, episodes=20)
    path, n_jobs = launch.plan([(task, ("inverse", "feedback", "q_learning"))], tmp_path / "a", settings)
    assert n_jobs == 2 and json.loads(path.read_text())["jobs"][1]["policies"] == ["feedback", "inverse"]
    launch.run_job(path, 1)
    direct = leaderboard.compute(task, ("inverse", "feedback"), tmp_path / "b", settings, log=lambda _: None)
    for policy in ("inverse", "feedback"):
        cell = json.loads(leaderboard.cell_path(tmp_path / "a", task, policy).read_text())
        assert cell["key"] == direct[policy]["key"] and cell["mape"] == direct[policy]["mape"]
    assert leaderboard.jobs(task, ("inverse", "feedback", "q_learning"), tmp_path / "a", settings) == (("q_learning",),)
    assert launch.plan([(task, ("inverse",))], tmp_path / "a", settings)[1] == 0  # nothing left to run


def test_a_composition_inside_a_hydra_app_is_the_same_as_outside():
    """A job runs inside Hydra's app, whose GlobalHydra is set: config.compose uses it."""
    from hydra import initialize_config_dir

    outside = config.compose(["system=tank", "train.seeds=3"])
    with initialize_config_dir(config_dir=str(config.conf_dir()), version_base="1.3"):
        assert config.compose(["system=tank", "train.seeds=3"]) == outside


@pytest.mark.parametrize("words, message", [
    (["launcher=nope"], "launcher='nope' is unknown; allowed: ['basic', 'joblib', 'joblib_2cores', 'local'"),
    (["launcher=slurm", "hydra.launcher.partitio=cpu"], "launcher=slurm hydra.launcher.partitio=cpu: Could not "
                                                         "override 'hydra.launcher.partitio'"),
    (["hydra.launcher.partition=cpu"], "hydra.launcher.partition=cpu: hydra.* settings are the launcher's"),
])
def test_a_bad_launcher_is_a_one_line_error_before_any_job(tmp_path, capsys, words, message):
    with pytest.raises(SystemExit):
        leaderboard_command.main(["tasks=cage", "policies=inverse", f"out={tmp_path}", *words])
    err = capsys.readouterr().err.strip()
    assert err.startswith(f"aquajax-leaderboard: error: {message}") and "\n" not in err
    assert not any(tmp_path.iterdir())  # no plan, no cell
    words = ("hydra.launcher.partition=cpu", "hydra.launcher.timeout_min=240",
             "+hydra.launcher.additional_parameters.account=me")
    assert leaderboard_command.parse(["launcher=slurm", *words]).hydra == words
    assert launch.check("slurm", words) is None


@pytest.mark.e2e  # the jobs start processes (joblib's workers, submitit's local jobs)
@pytest.mark.parametrize("launcher", ["joblib_2cores", "local"])
def test_the_cells_computed_through_a_launcher_are_the_cells_computed_in_process(tmp_path, monkeypatch, launcher):
    task = tasks.load("cage")._replace(train=TINY_CAGE)
    monkeypatch.setattr(tasks, "load", lambda name: task)
    words = ["tasks=cage", "policies=q_learning,q_learning+shield,inverse", "seeds=1", "episodes=20"]
    leaderboard_command.run(leaderboard_command.parse([*words, f"out={tmp_path / 'a'}", f"launcher={launcher}"]))
    leaderboard_command.run(leaderboard_command.parse([*words, f"out={tmp_path / 'b'}"]))
    launched, direct = (json.loads((tmp_path / x / "leaderboard.json").read_text())["cage"] for x in "ab")
    for policy in ("q_learning", "q_learning+shield", "inverse"):
        assert launched[policy]["mape"] == direct[policy]["mape"] and launched[policy]["key"] == direct[policy]["key"]
    (plan,) = (tmp_path / "a" / "jobs").glob("*/plan.json")
    assert len(json.loads(plan.read_text())["jobs"]) == 2  # the learner, the yardsticks
