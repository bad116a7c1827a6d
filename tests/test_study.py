"""aquajax-study: jobs of several experiments in one padded call give each job's results alone."""

import json

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from aquajax import config
from aquajax.commands import study as study_command
from aquajax.experiment import pipeline, study
from aquajax.reporting import rundir

TINY = ["train.episodes=30", "train.chunk=15", "train.seeds=2", "reference.last_day=57", "output.figures=false"]


def test_expand_follows_the_experiments_sweep():
    jobs = study.expand("paper_table4", "tracking", [])
    assert [sub for _, sub in jobs] == ["dw10_dt7", "dw10_dt10", "dw15_dt7", "dw15_dt10"]
    assert jobs[1][0][-2:] == ["discretise.dw=10", "discretise.dt=10"]
    assert study.expand("paper_table6", "tracking", []) == [(["+experiment=paper_table6", "mdp=tracking"], "")]


@pytest.mark.e2e  # the study trains in pinned processes, one per core
@pytest.mark.parametrize("mdp", ["tracking", "authors_code"])
def test_a_job_in_the_study_equals_the_job_alone(tmp_path, mdp):
    """Table 4 (four grids) and Fig. 6 train in one call; each job's tables are those of the job run alone."""
    overrides = TINY + ["baselines=[farm_table,dp]"]
    study_command.run(mdp, ["paper_table4", "paper_fig6_tank"], overrides, tmp_path, progress=False)
    for experiment, sub in (("paper_table4", "dw15_dt10"), ("paper_fig6_tank", "")):
        where = tmp_path / experiment / mdp / "latest" / sub
        job = [o for o, s in study.expand(experiment, mdp, overrides) if s == sub][0]
        alone, _ = pipeline.run(config.resolve(config.compose(job)), progress=False)
        files = sorted(where.rglob("q_tables.npz"))
        assert len(files) == len(alone)
        for path, point in zip(files, alone, strict=True):
            np.testing.assert_array_equal(np.load(path)["q"], point.q)
            metrics = json.loads(path.with_name("metrics.json").read_text())
            np.testing.assert_allclose(metrics["mape"]["per_seed"], point.metrics["mape"])
            dp = json.loads(path.with_name("baselines.json").read_text())["baselines"]["dp"]
            assert dp["mape"] == pytest.approx(point.baselines["dp"].metrics["mape"], rel=1e-6)
        settings = json.loads(files[0].with_name("metrics.json").read_text())["settings"]
        # Fig. 6's runs repeat Table 4's dw10_dt7 L2 point (same settings and seeds): trained once.
        assert settings["trained_with"] == {"runs": 2 * (4 * 3 + 1), "distinct_runs": 2 * 4 * 3, "jobs": 5}


@pytest.mark.e2e  # pinned processes
def test_a_cage_and_a_tank_group_both_write_their_outputs(tmp_path, monkeypatch):
    """Two training groups: the first one's outputs are written while the second trains; a failed
    write surfaces as the study's error."""
    overrides = TINY + ["baselines=[]", "train.seeds=1"]
    study_command.run("tracking", ["paper_fig6_tank", "paper_fig5_cage"], overrides, tmp_path, progress=False)
    for experiment in ("paper_fig6_tank", "paper_fig5_cage"):
        assert (tmp_path / experiment / "tracking" / "latest" / "metrics.json").is_file()

    def fail(*args, **kwargs):
        raise OSError("disk full")

    monkeypatch.setattr(rundir, "write_outputs", fail)
    with pytest.raises(OSError, match="disk full"):
        study_command.run("tracking", ["paper_fig6_tank", "paper_fig5_cage"], overrides, tmp_path / "again",
                          progress=False)


def test_distinct_runs_finds_the_repeats():
    setup = config.resolve(config.compose(TINY + ["system=tank"]))
    params, keys, _ = config.batch(setup)  # 2 seeds
    other = params._replace(agent=params.agent._replace(alpha=params.agent.alpha + 0.1))
    joined = jax.tree_util.tree_map(lambda *x: jnp.concatenate(x), params, other, params)
    first, of_run = study.distinct_runs(joined, jnp.concatenate([keys, keys, keys]))
    np.testing.assert_array_equal(first, [0, 1, 2, 3])
    np.testing.assert_array_equal(of_run, [0, 1, 2, 3, 0, 1])
    first, _ = study.distinct_runs(params, jnp.stack([keys[0], keys[0]]))
    np.testing.assert_array_equal(first, [0])  # the same settings and key


def test_bad_names_are_refused(capsys):
    with pytest.raises(SystemExit) as err:
        study_command.main(["tracking", "--experiments", "paper_table9"])
    assert err.value.code == 2
    assert "unknown experiment 'paper_table9'" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        study_command.main(["fast"])
    assert "unknown MDP preset 'fast'" in capsys.readouterr().err


def test_a_deep_learner_is_refused_before_anything_trains(capsys):
    with pytest.raises(SystemExit) as err:
        study_command.main(["tracking", "--experiments", "paper_fig5_cage", "--", "learner=ppo"])
    assert err.value.code == 2
    assert "learner=ppo: aquajax-study trains tables together" in capsys.readouterr().err
