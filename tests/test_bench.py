"""The benchmark's baselines: the fast Python loop equals the oracle loop, the C loop equals the
fast Python loop, and ``aquajax-bench`` prints both ratios."""

import json
import os
import shutil

import numpy as np
import pytest

from aquajax import config
from aquajax.commands import bench
from benchmarks import fastloop, loop

SHORT = ["reference.last_day=57", "discretise.w_max=70"]  # 56 steps, 63 states: stopping rule fires


def _single(overrides):
    setup = config.resolve(config.compose(overrides))
    return setup.static._replace(n_envs=1), setup.params


@pytest.fixture(scope="module")
def c_binary(tmp_path_factory):
    if shutil.which("cc") is None:
        pytest.skip("no C compiler (cc)")
    binary, note = bench.compile_c(tmp_path_factory.mktemp("c_loop"))
    assert binary is not None, note
    return binary


@pytest.mark.parametrize(
    "overrides",
    [
        ["learner=q_learning", "train.episodes=30", "train.stop_patience=0"],  # cage, the tuned MDP
        ["learner=q_learning", "system=tank", "train.episodes=30", "train.stop_patience=0"],
        ["mdp=authors_code", "train.episodes=30"],  # last_bins, 7-day steps, previous-day error, max-feed init
        ["mdp=literal", *SHORT, "train.episodes=400", "agent.t_eps=20"],  # the default stopping rule (patience 1)
        ["mdp=literal", "system=tank", *SHORT, "train.episodes=60", "reward=l1", "system.substeps=2"],
    ],
    ids=["cage", "tank", "cage_last_bins", "cage_stopping", "tank_l1_substeps"],
)
def test_fast_loop_equals_oracle_loop(overrides):
    static, params = _single(overrides)
    draws = fastloop.splitmix_draws(3, static.max_steps)
    oracle = loop.run(static, params, draws=draws)
    fast = fastloop.run(static, params, draws=draws)
    np.testing.assert_array_equal(fast.q, oracle.q)  # float64 equality
    assert fast.policy_changes == oracle.policy_changes
    assert (fast.episodes, fast.steps) == (oracle.episodes, oracle.steps)
    assert np.count_nonzero(fast.q) > 50  # the tables learnt something
    if "mdp=literal" in overrides and "system=tank" not in overrides:
        assert oracle.episodes < static.episodes  # the stopping rule fired, identically
    # Its default draws are loop.run's (NumPy, seeded); "splitmix" is the callable above.
    default = fastloop.run(static, params, episodes=5, seed=4)
    np.testing.assert_array_equal(default.q, loop.run(static._replace(episodes=5), params, seed=4).q)
    np.testing.assert_array_equal(fastloop.run(static, params, draws="splitmix", seed=3).q, fast.q)


def test_fast_loop_rejects_what_it_does_not_cover():
    static, params = _single(["train.episodes=2", "train.stop_on=plan"])
    with pytest.raises(ValueError, match="stop_on"):
        fastloop.run(static, params)
    with pytest.raises(ValueError, match="n_envs=1"):
        fastloop.run(static._replace(n_envs=2, stop_on="table"), params)
    with pytest.raises(ValueError, match="learner=q_lambda"):
        fastloop.run(static._replace(stop_on="table", learner="q_lambda"), params)


def test_splitmix_stream():
    draws = fastloop.splitmix_draws(12345, 7)
    for episode in (0, 3):
        assert draws(episode) == [fastloop.splitmix_uniform(12345, episode * 7 + i) for i in range(7)]
    u = np.asarray(fastloop.splitmix_draws(0, 10_000)(0))
    assert 0.0 <= u.min() and u.max() < 1.0 and abs(u.mean() - 0.5) < 0.01
    assert fastloop.splitmix64(0x9E3779B97F4A7C15) == 0xE220A8397B1DCDAF  # splitmix64's first output, seed 0


@pytest.mark.e2e  # compiles benchmarks/loop.c with cc and runs it
@pytest.mark.parametrize(
    "overrides",
    [
        ["learner=q_learning", "train.episodes=50", "train.stop_patience=0"],
        ["learner=q_learning", "system=tank", "train.episodes=20", "train.stop_patience=0"],
        ["mdp=authors_code", "train.episodes=20"],
        ["mdp=literal", *SHORT, "train.episodes=400", "agent.t_eps=20"],
    ],
    ids=["cage", "tank", "cage_last_bins", "cage_stopping"],
)
def test_c_loop_equals_fast_loop(c_binary, overrides):
    static, params = _single(overrides)
    fast = fastloop.run(static, params, draws="splitmix", seed=9)
    c = bench.run_c(c_binary, fastloop.problem(static, params), seed=9, dump=True)
    np.testing.assert_allclose(c["q"], fast.q, rtol=1e-9, atol=1e-12)
    assert c["policy_changes"] == fast.policy_changes
    assert (c["episodes"], c["steps"]) == (fast.episodes, fast.steps)
    assert c["checksum"] == pytest.approx(float(np.sum(fast.q)), rel=1e-9)
    assert c["steps_per_s"] > 0 and c["seconds"] >= 0


def test_c_loop_skipped_with_a_note(monkeypatch, tmp_path):
    monkeypatch.setattr(shutil, "which", lambda name: None)
    assert bench.compile_c(tmp_path) == (None, "skipped: no C compiler (cc) found")
    binary, note = bench.compile_c(tmp_path, source=tmp_path / "missing.c")
    assert binary is None and note.startswith("skipped:") and "not found" in note


@pytest.mark.e2e
def test_bench_main_prints_both_ratios(capsys):
    bench.main(["--case", "cage_64x1", "--quick"])
    lines = capsys.readouterr().out.strip().splitlines()
    assert len(lines) == 1
    row = json.loads(lines[0])
    assert row["case"] == "cage_64x1" and "error" not in row, row
    for key in ("env_steps_per_s", "one_process_env_steps_per_s", "workers", "compile_s", "peak_rss_mb",
                "q_tables_mb", "python_env_steps_per_s", "ratio_vs_python", "c_env_steps_per_s", "ratio_vs_c",
                "c_loop"):
        assert key in row
    # One pinned process per core (aquajax.workers), as aquajax-study trains.
    assert row["workers"] == min(64, len(os.sched_getaffinity(0)))
    assert row["env_steps_per_s"] > 0 and row["one_process_env_steps_per_s"] > 0 and row["ratio_vs_python"] > 0
    if shutil.which("cc"):
        assert row["c_loop"].startswith("cc -O3") and row["ratio_vs_c"] > 0
    else:
        assert row["ratio_vs_c"] is None and row["c_loop"].startswith("skipped")
