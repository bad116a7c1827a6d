import chex
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from aquajax.sim import env, forcing, growth, reference
from aquajax.tabular import discretise, qlearning
from aquajax.training import runner, train
from benchmarks import loop

P = growth.preset("thailand")
SHORT = reference.thailand(1, 57)  # 56 steps: fast, and long enough to cross time bins


def _setup(system="cage", reward="l2", timing="current", episode_end="fixed", episodes=40,
           n_envs=1, patience=0, max_steps=None, chunk=10, gamma=0.8, lam=0.5, q_max=0.0, dw=10.0,
           stop_on="table"):
    n_temp = 3 if system == "tank" else 1
    cfg = env.EnvConfig(system, 4, n_temp, SHORT.n_steps, reward_timing=timing)
    temps = env.temperature_grid(3, 29.6, 30.7, P) if system == "tank" else None
    ep = env.make_params(P, SHORT.weight, forcing.constant(1), env.feed_grid(4), temps, reward, lam=lam)
    grid = discretise.make(dw, 7, SHORT.w0, 60.0, SHORT.n_steps)
    static = train.TrainStatic(
        cfg, grid, n_envs=n_envs, episodes=episodes, chunk=chunk, episode_end=episode_end,
        max_steps=max_steps or SHORT.n_steps, stop_on=stop_on, per_env_systems=False, learner="q_learning",
        learner_options=(),
    )
    agent = train.AgentParams(*[jnp.float32(x) for x in (0.3, gamma, 0.9, 20.0, 0.0, q_max, patience)],
                              learner={"trace_decay": jnp.float32(0.0)})  # q_lambda's, for tests that switch to it
    return static, train.TrainParams(ep, agent)


def _batch(params, n):
    return jax.tree_util.tree_map(lambda x: jnp.broadcast_to(x, (n,) + jnp.shape(x)), params)


def test_td_error_by_hand():
    q_tm1 = jnp.array([1.0, 2.0, 3.0])
    q_t = jnp.array([0.5, 4.0, -1.0])
    delta = qlearning.td_error(q_tm1, jnp.int32(1), jnp.float32(-0.25), jnp.float32(0.8), q_t)
    assert float(delta) == pytest.approx(-0.25 + 0.8 * 4.0 - 2.0)
    terminal = qlearning.td_error(q_tm1, jnp.int32(0), jnp.float32(-0.25), jnp.float32(0.0), q_t)
    assert float(terminal) == pytest.approx(-1.25)
    table = jnp.zeros(6)
    table = qlearning.scatter_add(table, jnp.array([4, 1, 4]), jnp.array([0.1, 0.2, 0.3]))
    np.testing.assert_allclose(table, [0, 0.2, 0, 0, 0.4, 0], atol=1e-7)
    # One update: Q += alpha * delta.
    q = qlearning.scatter_add(q_tm1, jnp.int32(1), 0.1 * delta)
    assert float(q[1]) == pytest.approx(2.0 + 0.1 * (-0.25 + 3.2 - 2.0))


def test_exploration_schedule_and_choice():
    p = qlearning.greedy_probability(jnp.float32(6000.0), 0.9, 6000.0)
    assert float(p) == pytest.approx(1 - 0.9 * np.exp(-1))
    assert float(qlearning.greedy_probability(0.0, 0.9, 6000.0)) == pytest.approx(0.1)
    q_s = jnp.array([0.0, 3.0, 1.0, 2.0])
    choose = lambda u, p: int(qlearning.epsilon_greedy(q_s, jnp.float32(u), jnp.float32(p)))  # noqa: E731
    assert choose(0.05, 0.1) == 1  # greedy
    assert [choose(u, 0.2) for u in (0.2, 0.39, 0.41, 0.61, 0.81, 0.9999)] == [0, 0, 1, 2, 3, 3]
    np.testing.assert_array_equal(qlearning.row_argmax(jnp.array([[0.0, 0.0], [1.0, 2.0]])), [0, 1])


def _trainer_vs_loop(static, params):
    _, _, fn = train.make_train(static)
    key = jax.random.PRNGKey(7)
    state, log = jax.jit(fn)(key[None], _batch(params, 1))
    draws = lambda episode: np.asarray(train.episode_draws(key, episode, static.max_steps, 1))[:, 0]  # noqa: E731
    oracle = loop.run(static, params, draws=draws)
    q = np.asarray(train.tables(state))[0].reshape(-1)
    return int(state.episode[0]), q, np.asarray(log.policy_changes)[:, 0], oracle


@pytest.mark.parametrize(
    "kwargs",
    [
        dict(),
        dict(reward="l1", timing="next", gamma=0.99),
        dict(system="tank", reward="l2_l1", q_max=1.0),
        dict(episode_end="last_bins", max_steps=80, dw=5.0, timing="previous"),
        dict(patience=2, episodes=200, chunk=25),
        dict(patience=3, episodes=200, chunk=25, stop_on="plan", timing="next", gamma=1.0),
    ],
)
def test_one_run_one_env_equals_plain_loop(kwargs):
    static, params = _setup(**kwargs)
    episodes, q, changes, oracle = _trainer_vs_loop(static, params)
    assert episodes == oracle.episodes
    np.testing.assert_allclose(q, oracle.q, rtol=2e-4, atol=2e-6)
    np.testing.assert_array_equal(changes[: oracle.episodes], oracle.policy_changes)
    assert np.all(changes[oracle.episodes:] == -1)
    assert np.count_nonzero(oracle.q) > 10  # the comparison is not between empty tables
    if float(params.agent.stop_patience):
        assert oracle.episodes < static.episodes  # the stopping rule fired, identically


@pytest.mark.parametrize("system", ["cage", "tank"])
def test_greedy_table_stays_the_tables_argmax(system):
    """One env per run: the greedy table a step keeps (rescanning only the row it writes) is,
    after training, the greedy action of every state of every run's table."""
    static, params = _setup(system=system, episodes=30)
    _, _, fn = train.make_train(static)
    state, _ = jax.jit(fn)(jax.random.split(jax.random.PRNGKey(3), 4), _batch(params, 4))
    chex.assert_shape(state.learner.greedy, (static.grid.n_states, 4))
    np.testing.assert_array_equal(state.learner.greedy, np.argmax(np.asarray(state.learner.q), axis=-1))
    assert np.ptp(np.asarray(state.learner.greedy)) > 0  # training moved greedy actions off their start


def test_batched_shapes_and_determinism():
    static, params = _setup(n_envs=3, episodes=20)
    S, A = static.grid.n_states, static.env.n_actions
    dims = chex.Dimensions(R=5, S=S, Q=S * A, N=20)
    init, run_chunk, fn = train.make_train(static)
    keys = jax.random.split(jax.random.PRNGKey(0), dims.R)
    batched = _batch(params, dims.R)
    state, log = jax.jit(fn)(keys, batched)
    chex.assert_shape(state.learner.q, (S, dims.R, A))
    q = train.tables(state)
    chex.assert_shape(q, (dims.R, S, A))
    chex.assert_shape(state.policy, dims["SR"])
    assert state.learner._fields == ("q",)  # several envs per run: no greedy table
    chex.assert_shape([state.episode, state.stopped, state.unchanged], dims["R"])
    chex.assert_shape([log.policy_changes, log.final_weight], dims["NR"])
    again, _ = jax.jit(fn)(keys, batched)
    np.testing.assert_array_equal(state.learner.q, again.learner.q)
    assert not np.allclose(q[0], q[1])  # different seeds, different tables
    # Runs of a batch are independent: run 2 alone gives the same table as in the batch.
    alone, _ = jax.jit(fn)(keys[2:3], _batch(params, 1))
    np.testing.assert_array_equal(train.tables(alone)[0], q[2])


@pytest.mark.slow  # about 9 s: make test-all
def test_several_envs_average_duplicate_updates():
    """Two envs that always act alike write each entry with the mean of two equal TD errors,
    so a 2-env run with eps0 = 0 equals the 1-env run."""
    static1, params = _setup(episodes=10)
    params = params._replace(agent=params.agent._replace(eps0=jnp.float32(0.0)))
    static2 = static1._replace(n_envs=2)
    key = jax.random.PRNGKey(3)[None]
    one, _ = jax.jit(train.make_train(static1)[2])(key, _batch(params, 1))
    two, _ = jax.jit(train.make_train(static2)[2])(key, _batch(params, 1))
    np.testing.assert_allclose(two.learner.q, one.learner.q, rtol=1e-6, atol=1e-8)
    assert np.count_nonzero(np.asarray(one.learner.q)) > 0


@pytest.mark.slow  # about 9 s: make test-all
def test_several_envs_differ_and_learn():
    static, params = _setup(episodes=30, n_envs=8)
    key = jax.random.PRNGKey(3)[None]
    state, log = jax.jit(train.make_train(static)[2])(key, _batch(params, 1))
    one, _ = jax.jit(train.make_train(static._replace(n_envs=1))[2])(key, _batch(params, 1))
    visited = np.count_nonzero(np.asarray(state.learner.q))
    assert visited > np.count_nonzero(np.asarray(one.learner.q))  # 8 explorers cover more of the table


def test_no_retrace_across_hyperparameters():
    static, params = _setup(episodes=10)
    init, run_chunk, _ = train.make_train(static)
    chunk = jax.jit(chex.assert_max_traces(run_chunk, n=1))
    init = jax.jit(init)
    keys = jax.random.split(jax.random.PRNGKey(0), 2)
    for alpha, gamma, lam in ((0.1, 0.8, 0.5), (0.5, 0.99, 0.1), (0.2, 0.5, 0.0)):
        p = params._replace(
            agent=params.agent._replace(alpha=jnp.float32(alpha), gamma=jnp.float32(gamma)),
            env=params.env._replace(lam=jnp.float32(lam)),
        )
        b = _batch(p, 2)
        chunk(init(keys, b), b)


@pytest.mark.slow  # about 13 s: make test-all
def test_fit_stops_early_and_reports_episodes():
    static, params = _setup(patience=3, episodes=400, chunk=20)
    keys = jax.random.split(jax.random.PRNGKey(1), 4)
    res = runner.fit(static, _batch(params, 4), keys, progress=False)
    episodes = np.asarray(res.state.episode)
    assert np.all(np.asarray(res.state.stopped))
    assert np.all(episodes < 400) and np.all(episodes >= 3)
    assert res.policy_changes.shape == (4, episodes.max())
    for r in range(4):
        tail = res.policy_changes[r, episodes[r] - 3: episodes[r]]
        np.testing.assert_array_equal(tail, 0)


@pytest.mark.parametrize(
    "change, match",
    [
        (dict(episode_end="forever"), "unknown train.episode_end 'forever'"),
        (dict(stop_on="weights"), "unknown train.stop_on 'weights'"),
        (dict(n_envs=0), "train.envs_per_run=0 must be an integer >= 1"),
        (dict(max_steps=10), "train.max_steps=10 must equal"),
        (dict(learner="sarsa"), r"unknown learner 'sarsa'; allowed: \['double_q', 'dyna_q', 'expected_sarsa', "
                               r"'q_lambda', 'q_learning', 'ppo'\]"),
        (dict(learner="dyna_q", learner_options=(("planning_steps", -1),)),
         "learner.planning_steps=-1 is out of range; allowed: a whole number >= 0"),
        (dict(learner_options=(("trace_length", 8),)),
         r"learner.trace_length is not a setting of learner=q_learning; its static settings: \[\]"),
    ],
)
def test_bad_static(change, match):
    static, _ = _setup()
    with pytest.raises(ValueError, match=match):
        train.make_train(static._replace(**change))


def test_bad_agent():
    _, params = _setup()
    with pytest.raises(ValueError, match=r"agent.alpha=1.5 is out of range; allowed: \(0, 1\]"):
        train.check_agent(params.agent._replace(alpha=1.5))
    with pytest.raises(ValueError, match="agent.t_eps=0.0"):
        train.check_agent(params.agent._replace(t_eps=0.0))
    with pytest.raises(ValueError, match="agent.stop_patience=1.5"):
        train.check_agent(params.agent._replace(stop_patience=1.5))


def test_patience_is_a_leaf_per_run():
    """Runs with different patience train in one call and stop at different episodes."""
    static, params = _setup(episodes=300, chunk=50)
    batch = _batch(params, 3)
    batch = batch._replace(agent=batch.agent._replace(stop_patience=jnp.array([2.0, 6.0, 0.0])))
    keys = jnp.stack([jax.random.PRNGKey(4)] * 3)
    state, _ = jax.jit(train.make_train(static)[2])(keys, batch)
    episodes = np.asarray(state.episode)
    assert episodes[0] < episodes[1] < episodes[2] == 300


@pytest.mark.slow  # about 13 s: make test-all
def test_env_steps_count_the_steps_taken():
    """last_bins episodes end early: the step count is the plain loop's, not episodes x max_steps."""
    static, params = _setup(episode_end="last_bins", max_steps=80, dw=5.0, timing="previous", episodes=60)
    key = jax.random.PRNGKey(7)
    res = runner.fit(static, _batch(params, 1), key[None], progress=False)
    draws = lambda episode: np.asarray(train.episode_draws(key, episode, static.max_steps, 1))[:, 0]  # noqa: E731
    oracle = loop.run(static, params, draws=draws)
    assert int(res.env_steps[0]) == oracle.steps < 60 * 80


@pytest.mark.parametrize(
    "kwargs",
    [dict(patience=2), dict(episode_end="last_bins", max_steps=80, timing="previous"),
     dict(patience=3, stop_on="plan"), dict(n_envs=3)],
)
@pytest.mark.slow  # about 17 s a case: make test-all
def test_padded_grids_train_like_each_grid_alone(kwargs):
    """Runs of two resolutions in one padded call equal each resolution trained alone, bit for bit."""
    static_a, params = _setup(episodes=100, chunk=25, **kwargs)
    grid_b = discretise.make(5.0, 3, SHORT.w0, 60.0, SHORT.n_steps)
    static_b = static_a._replace(grid=grid_b)
    s_a, s_b = static_a.grid.n_states, grid_b.n_states
    padded = static_a._replace(n_states=max(s_a, s_b))
    grids = jax.tree_util.tree_map(lambda *x: jnp.concatenate(x), discretise.as_params(static_a.grid, 2),
                                   discretise.as_params(grid_b, 2))
    keys = jax.random.split(jax.random.PRNGKey(2), 4)
    state, log = jax.jit(train.make_train(padded)[2])(keys, _batch(params, 4)._replace(grid=grids))
    alone_a, log_a = jax.jit(train.make_train(static_a)[2])(keys[:2], _batch(params, 2))
    alone_b, log_b = jax.jit(train.make_train(static_b)[2])(keys[2:], _batch(params, 2))
    q = np.asarray(train.tables(state))
    assert s_b > s_a
    np.testing.assert_array_equal(q[:2, :s_a], train.tables(alone_a))
    np.testing.assert_array_equal(q[:2, s_a:], 0.0)  # padding rows are never visited
    np.testing.assert_array_equal(q[2:], train.tables(alone_b))
    np.testing.assert_array_equal(log.policy_changes, np.concatenate([log_a.policy_changes, log_b.policy_changes], 1))
    np.testing.assert_array_equal(state.episode, np.concatenate([alone_a.episode, alone_b.episode]))


@pytest.mark.slow  # about 16 s a case: make test-all
@pytest.mark.parametrize("kwargs", [dict(patience=2), dict(n_envs=3), dict(episode_end="last_bins", max_steps=80)])
def test_results_do_not_depend_on_the_number_of_devices(kwargs):
    """3 runs on the suite's 2 host devices (padded to 4) equal the same 3 runs on one device."""
    assert len(jax.devices()) == 2  # tests/conftest.py
    static, params = _setup(episodes=60, chunk=20, **kwargs)
    keys = jax.random.split(jax.random.PRNGKey(5), 3)
    two = runner.fit(static, _batch(params, 3), keys, progress=False)
    one = runner.fit(static, _batch(params, 3), keys, progress=False, devices=jax.devices()[:1])
    np.testing.assert_array_equal(two.state.learner.q, one.state.learner.q)
    np.testing.assert_array_equal(two.policy_changes, one.policy_changes)
    np.testing.assert_array_equal(two.env_steps, one.env_steps)
    assert two.state.learner.q.shape[1] == 3


@pytest.mark.slow  # about 36 s of compilation: make test-all
def test_stopped_runs_leave_the_batch_with_the_same_results(tmp_path, monkeypatch):
    """Compaction (stopped runs leave the working batch) changes no run's result, nor a resume."""
    sizes = []
    working = runner.Working
    monkeypatch.setattr(runner, "Working", lambda state, params, live, devices: sizes.append(len(live))
                        or working(state, params, live, devices))
    static, params = _setup(episodes=300, chunk=10)
    batch = _batch(params, 5)
    batch = batch._replace(agent=batch.agent._replace(stop_patience=jnp.array([2.0, 3.0, 4.0, 8.0, 0.0])))
    keys = jax.random.split(jax.random.PRNGKey(3), 5)
    masked = runner.fit(static, batch, keys, progress=False, compact_from=0)
    assert sizes == [5]
    compacted = runner.fit(static, batch, keys, progress=False, compact_from=1)
    assert sizes[:2] == [5, 5] and sizes[2:] == [2, 1]  # the batch shrank twice
    episodes = np.asarray(masked.state.episode)
    assert len(set(episodes.tolist())) >= 3 and episodes[-1] == 300  # runs stopped at different chunks
    for a, b in zip(jax.tree_util.tree_leaves(compacted.state), jax.tree_util.tree_leaves(masked.state), strict=True):
        np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(compacted.policy_changes, masked.policy_changes)
    np.testing.assert_array_equal(compacted.env_steps, masked.env_steps)
    # Interrupted once the batch has shrunk, then resumed: the same again.
    path, calls = tmp_path / "ckpt.npz", []
    stop = lambda: calls.append(1) or len(calls) == 12  # noqa: E731
    with pytest.raises(runner.Interrupted):
        runner.fit(static, batch, keys, progress=False, compact_from=1, checkpoint=path, should_stop=stop)
    resumed = runner.fit(static, batch, keys, progress=False, compact_from=1, checkpoint=path)
    np.testing.assert_array_equal(resumed.state.learner.q, masked.state.learner.q)
    np.testing.assert_array_equal(resumed.policy_changes, masked.policy_changes)
    np.testing.assert_array_equal(resumed.env_steps, masked.env_steps)


def test_bad_compaction_setting():
    static, params = _setup()
    with pytest.raises(ValueError, match="compact_from=-1 must be an integer >= 0"):
        runner.fit(static, _batch(params, 1), jax.random.PRNGKey(0)[None], progress=False, compact_from=-1)
