"""Versioned tasks: each task's content is held against its version (a change needs a new version
and a new hash here), and the leaderboard computes a cell once per task version."""

import json

import numpy as np
import pytest

from aquajax.commands import leaderboard as leaderboard_command
from aquajax.experiment import tasks
from aquajax.reporting import leaderboard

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
    task = tasks.load("cage")._replace(train=("reference.last_day=57", "discretise.w_max=80"))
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


@pytest.mark.slow  # a tiny table trained twice, three seasons of 4 farms replanned: make test-all
def test_a_tabular_learner_has_replanned_cells_on_farms_judged_on_the_same_season(tmp_path):
    """On farms the replanned tables are cells of their own (not on cages); the tables' cell is the
    same whether the replanned ones are computed with it (three seasons) or not (one)."""
    task = tasks.load("farm_weekly")
    task = task._replace(train=("reference.last_day=57", "discretise.w_max=80"), judge={**task.judge, "farms": 4})
    assert "q_learning+replan" not in leaderboard.policies(tasks.load("cage"))
    settings = leaderboard.Settings(seeds=2, episodes=200, mpc_systems=1)
    wanted = ("q_learning", "q_learning+replan", "q_learning+replan+shield")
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


TINY_PPO = ("reference.last_day=57", "discretise.w_max=80", "learner.chunks=2", "learner.rejax.total_timesteps=2048",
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
