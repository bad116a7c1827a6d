"""Warm starts (agent.q_init_from): a learner's tables start from a model-based solution."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from aquajax import config
from aquajax.baselines import dp, suite
from aquajax.experiment import pipeline
from aquajax.training import train

SHORT = ["reference.last_day=85", "train.seeds=2", "train.episodes=20", "train.chunk=10"]


def _setup(*overrides):
    return config.resolve(config.compose([*SHORT, *overrides]))


@pytest.mark.slow  # 15 s: make test-all
def test_a_dp_warm_start_begins_at_the_table_dp_and_deploys_its_policy():
    """Before any learning the tables are the table DP's action values, so they deploy its greedy
    policy and track as the DP baseline does."""
    setup = _setup("agent.q_init_from=dp", "baselines=[dp]")
    params, keys, _ = config.batch(setup)
    s = setup.static
    baselines = suite.run(setup.baselines, jax.tree_util.tree_map(lambda x: x[:1], params.env),
                          params.agent.gamma[:1], s.env, s.grid, s.episode_end, s.max_steps)
    q_dp = baselines["dp"].extra["q"][0]
    assert params.q0.shape == (2, s.grid.n_states, s.env.n_actions)
    np.testing.assert_array_equal(params.q0, np.broadcast_to(q_dp, params.q0.shape))
    init, _, _ = train.make_train(s)
    q = train.tables(init(keys, params))
    np.testing.assert_array_equal(q, params.q0)
    _, tried, _, scores = pipeline.evaluate_tables(setup, params, q)
    assert not np.asarray(tried).any()  # nothing moved from the warm start yet
    np.testing.assert_allclose(scores["mape"], baselines["dp"].metrics["mape"][0], rtol=1e-5)


@pytest.mark.slow  # 15 s: make test-all
def test_a_warm_start_without_exploration_learns_along_its_greedy_path():
    """With eps0 0 every seed acts greedily on the same deterministic cage, so the seeds agree, and
    training moves only entries of the states the greedy path visits."""
    setup = _setup("agent.q_init_from=dp", "agent.eps0=0", "baselines=[]")
    (result,), _ = pipeline.run(setup, progress=False)
    np.testing.assert_array_equal(result.q[0], result.q[1])
    moved_states = np.flatnonzero(result.tried[0].any(axis=-1))
    visited = np.unique(np.asarray(dp.visited_states(jax.tree_util.tree_map(lambda x: x[0], result.rollout),
                                                     setup.static.grid)))
    assert 0 < moved_states.size <= 2 * visited.size  # a few states off the final path, not the table
    assert not result.tried[0].all()


@pytest.mark.slow  # 23 s (the fine DP): make test-all
def test_the_fine_dp_warm_start_is_its_values_on_the_table():
    """fine_dp: each entry is the step's reward from the bin's centre on its time bin's first day plus
    the fine DP's value of the weight it leads to; its greedy table tracks as well as the table DP's
    (on this 85-day task: 23.1 % against 27.2 %; both misjudge the first weight bin)."""
    setup = _setup("agent.q_init_from=fine_dp", "baselines=[]")
    params, _, _ = config.batch(setup)
    s, o = setup.static, setup.baselines
    assert params.q0.shape == (2, s.grid.n_states, s.env.n_actions)
    assert np.isfinite(np.asarray(params.q0)).all() and (np.asarray(params.q0) < 0).all()
    p = jax.tree_util.tree_map(lambda x: x[0], params.env)
    w_grid = dp.fine_grid(p.w_ref, o.fine_dw, *o.fine_range)
    solution = dp.solve_fine(p, s.env, w_grid)
    wbin, tbin = 3, 2  # the state (weight bin 3, time bin 2) by hand
    w, day = s.grid.w_min + s.grid.dw * (wbin + 0.5), tbin * s.grid.dt
    w_next, r, _ = dp.all_actions(jnp.float32(w), jnp.int32(day), p, s.env)
    expected = r + jnp.interp(w_next, w_grid, solution.value[day + 1])
    np.testing.assert_allclose(params.q0[0, tbin * s.grid.n_wbins + wbin], expected, rtol=1e-5)
    fine = pipeline.evaluate_tables(setup, params, params.q0)[3]["mape"]
    table_dp = _setup("agent.q_init_from=dp", "baselines=[]")
    dp_params = config.batch(table_dp)[0]
    assert float(fine[0]) <= float(pipeline.evaluate_tables(table_dp, dp_params, dp_params.q0)[3]["mape"][0])


@pytest.mark.parametrize("override, match", [
    ("agent.q_init_from=oracle", r"agent.q_init_from='oracle' is unknown; allowed: \['none', 'dp', 'fine_dp'\]"),
    ("evaluate.unvisited=nearest", r"evaluate.unvisited=nearest needs agent.q_init_from=none"),
])
def test_bad_warm_starts(override, match):
    with pytest.raises(ValueError, match=match):
        _setup("agent.q_init_from=dp" if "unvisited" in override else "train.seeds=2", override)


def test_a_warm_start_is_part_of_a_runs_fingerprint():
    plain, warm = _setup(), _setup("agent.q_init_from=dp")
    assert "q_init_from" not in config.describe(plain)
    assert config.describe(warm)["warm_start_options"] == {"dp_weights_per_bin": 16, "dp_tol": 1e-6}
    assert config.fingerprint(plain) != config.fingerprint(warm)


def test_a_study_pads_warm_tables_to_its_largest_grid():
    from aquajax.experiment import study

    q0 = jnp.arange(24.0).reshape(2, 3, 4)
    padded = study._padded_tables(q0, 5)
    assert padded.shape == (2, 5, 4)
    np.testing.assert_array_equal(padded[:, :3], q0)
    np.testing.assert_array_equal(padded[:, 3:], 0)
    assert study._padded_tables(None, 5) is None
