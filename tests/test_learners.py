"""The learners: each one's functions alone on hand-computed transitions (chex shapes), then in the
trainer (where they reduce to Q-learning, bit for bit; resumed across chunks; split over parts of
the batch), and their learner.* settings."""

import chex
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from test_train import _batch, _setup

from aquajax import learners
from aquajax.learners import AgentParams, Shape, Transition
from aquajax.training import runner, train

S, A, R = 4, 3, 2


def _agent(alpha=0.5, gamma=0.9):
    values = (alpha, gamma, 0.9, 100.0, 0.0, 0.0, 0.0)
    # every learner's per-run settings at hand (q_lambda's lambda 0: one-step Q-learning)
    return AgentParams(*[jnp.full((R,), x, jnp.float32) for x in values], learner={"trace_decay": jnp.zeros((R,))})


def _tables(learner, agent):
    state = learner.init(jnp.zeros((S, R, A)))
    q = jnp.zeros((S, R, A)).at[1, :, 2].set(1.0).at[2, 0, 1].set(2.0)  # run 0: state 2 prefers action 1
    return state._replace(q=q, **({"greedy": jnp.argmax(q, -1).astype(jnp.int32)} if "greedy" in state._fields
                                  else {}))


@pytest.mark.parametrize("n_envs", [1, 2])
def test_q_learning_update_by_hand(n_envs):
    learner = learners.make("q_learning", Shape(S, A, n_envs))
    agent = _agent()
    state = _tables(learner, agent)
    s = jnp.full((n_envs, R), 1, jnp.int32)  # every env of both runs in state 1
    cursor = learner.start(state, s)
    chex.assert_shape(cursor.greedy, (n_envs, R))
    np.testing.assert_array_equal(cursor.greedy, 2)
    a = learner.act(state, cursor, jnp.zeros((n_envs, R)), jnp.full((R,), 0.5))  # u < p: greedy
    np.testing.assert_array_equal(a, 2)
    tr = Transition(s=s, a=a, r=jnp.full((n_envs, R), -0.5), discount=jnp.array([[0.9, 0.0]] * n_envs),
                    s_next=jnp.full((n_envs, R), 2, jnp.int32))
    new, cursor, written = learner.update(state, cursor, tr, agent, jnp.ones((n_envs, R), bool))
    chex.assert_shape(new.q, (S, R, A))
    # run 0: 1 + 0.5 * (-0.5 + 0.9 * 2 - 1) = 1.15; run 1 (terminal): 1 + 0.5 * (-0.5 - 1) = 0.25
    np.testing.assert_allclose(new.q[1, :, 2], [1.15, 0.25], rtol=1e-6)
    np.testing.assert_array_equal(np.asarray(new.q).sum() - new.q[1, :, 2].sum(), 2.0)  # nothing else moved
    np.testing.assert_array_equal(cursor.greedy, [[1, 0]] * n_envs)  # the next states' greedy actions
    np.testing.assert_array_equal(learner.greedy(new), np.argmax(np.asarray(new.q), -1))
    if n_envs == 1:
        np.testing.assert_array_equal(written.s, [1, 1])
        np.testing.assert_array_equal(written.before, [2, 2])
        np.testing.assert_array_equal(written.after, [2, 2])  # run 1's 0.25 still beats 0
    else:
        assert written is None


def test_masked_transitions_leave_the_table():
    learner = learners.make("q_learning", Shape(S, A, 1))
    agent = _agent()
    state = _tables(learner, agent)
    s = jnp.ones((1, R), jnp.int32)
    tr = Transition(s=s, a=jnp.zeros((1, R), jnp.int32), r=jnp.full((1, R), 3.0), discount=jnp.zeros((1, R)),
                    s_next=s)
    new, _, written = learner.update(state, learner.start(state, s), tr, agent, jnp.array([[True, False]]))
    np.testing.assert_allclose(new.q[1, :, 0], [1.5, 0.0])  # run 1 did not learn
    np.testing.assert_array_equal(written.after, [0, 2])  # run 0's action 0 (1.5) now beats action 2 (1)


def test_exploration_draws_pick_every_action():
    learner = learners.make("q_learning", Shape(S, A, 1))
    state = _tables(learner, _agent())
    cursor = learner.start(state, jnp.ones((1, R), jnp.int32))
    u = jnp.array([[0.5, 0.99]])  # p_greedy 0.4: both explore, 0.5 -> (0.1 / 0.6) * 3 -> 0; 0.99 -> 2
    np.testing.assert_array_equal(learner.act(state, cursor, u, jnp.full((R,), 0.4)), [[0, 2]])


def test_unknown_learner_is_named():
    with pytest.raises(ValueError, match=r"^unknown learner 'dqn'; allowed: \['double_q', 'dyna_q', 'expected_sarsa', "
                                         r"'q_lambda', 'q_learning'\]$"):
        learners.make("dqn", Shape(S, A, 1))


def test_every_learner_module_has_its_config_file():
    """Adding a learner is one module and one config file: the two lists are the same (the deep
    learners are rejax's, each with its config file)."""
    from aquajax import config

    files = sorted(p.stem for p in (config.conf_dir() / "learner").glob("*.yaml"))
    assert files == sorted(learners.NAMES + learners.DEEP) and "q_learning" in files


# ----------------------------------------------------------------------------- the other learners, by hand


def _transition(n_envs, s, a, r, discount, s_next, **extra):
    """A Transition of ``n_envs`` identical envs from per-run values (R,)."""
    rows = lambda x, dtype=jnp.float32: jnp.broadcast_to(jnp.asarray(x, dtype), (n_envs, R))  # noqa: E731
    return Transition(s=rows(s, jnp.int32), a=rows(a, jnp.int32), r=rows(r), discount=rows(discount),
                      s_next=rows(s_next, jnp.int32), **extra)


def _learn(n_envs):
    return jnp.ones((n_envs, R), bool)


@pytest.mark.parametrize("n_envs", [1, 2])
def test_q_lambda_update_by_hand(n_envs):
    """Two steps of replacing traces, lambda 0.5: run 0 acts greedily twice (the first pair keeps
    its trace 0.45 into the second step), run 1 explores in the second step (its trace is cut)."""
    learner = learners.make("q_lambda", Shape(S, A, n_envs), {"trace_length": 4})
    agent = _agent()._replace(learner={"trace_decay": jnp.full((R,), 0.5)})
    state = _tables(learner, agent)
    cursor = learner.start(state, jnp.full((n_envs, R), 1, jnp.int32))
    chex.assert_shape([cursor.pair, cursor.trace], (4, n_envs, R))
    # Step 1, both runs in state 1, greedy action 2: run 0 reaches state 2, run 1 stays in state 1.
    # run 0: 1 + 0.5 (-0.5 + 0.9 * 2 - 1) = 1.15; run 1: 1 + 0.5 (-0.5 + 0.9 * 1 - 1) = 0.7
    state, cursor, written = learner.update(state, cursor, _transition(n_envs, 1, 2, -0.5, 0.9, [2, 1]), agent,
                                            _learn(n_envs))
    assert written is None and not learner.writes_once
    np.testing.assert_allclose(state.q[1, :, 2], [1.15, 0.7], rtol=1e-6)
    np.testing.assert_allclose(cursor.trace[0], 0.45, rtol=1e-6)  # 0.9 * 0.5
    np.testing.assert_array_equal(cursor.greedy, [[1, 2]] * n_envs)
    # Step 2. run 0: state 2, greedy action 1, to state 3: delta = 0.1 + 0 - 2 = -1.9, so
    # Q(2, 1) = 2 - 0.95 = 1.05 and Q(1, 2) = 1.15 - 0.5 * 1.9 * 0.45 = 0.7225.
    # run 1: state 1, action 0 (0 < 0.7: exploratory): delta = 0.1, Q(1, 0) = 0.05, Q(1, 2) stays 0.7.
    tr = _transition(n_envs, [2, 1], [1, 0], 0.1, 0.9, 3)
    state, cursor, _ = learner.update(state, cursor, tr, agent, _learn(n_envs))
    q = np.asarray(state.q)
    np.testing.assert_allclose([q[2, 0, 1], q[1, 0, 2], q[1, 1, 0], q[1, 1, 2]], [1.05, 0.7225, 0.05, 0.7],
                               rtol=1e-6)
    assert np.count_nonzero(q) == 4  # Q(1, 2) of both runs, run 0's Q(2, 1), run 1's Q(1, 0): nothing else
    np.testing.assert_allclose(cursor.trace[:2, 0], [[0.2025, 0.0], [0.45, 0.45]], rtol=1e-6)  # run 1's first: cut


def test_trace_buffer_replaces_accumulates_and_cuts():
    """A revisit moves its pair to the newest slot (the older slot emptied), with trace 1 (replacing)
    or 1 plus its decayed trace (accumulating); an exploratory action cuts every trace."""
    from aquajax.learners import q_lambda

    cursor = q_lambda.Cursor(greedy=None, pair=jnp.array([[7], [9], [0]]), trace=jnp.array([[0.5], [0.25], [0.0]]),
                             slot=jnp.int32(2), scratch=None)
    index, greedy = jnp.array([7]), jnp.array([True])
    pair, trace = q_lambda.visit(cursor, index, greedy, accumulating=False)
    np.testing.assert_array_equal(pair[:, 0], [7, 9, 7])
    np.testing.assert_array_equal(trace[:, 0], [0.0, 0.25, 1.0])
    _, trace = q_lambda.visit(cursor, index, greedy, accumulating=True)
    np.testing.assert_array_equal(trace[:, 0], [0.0, 0.25, 1.5])
    _, trace = q_lambda.visit(cursor, jnp.array([4]), jnp.array([False]), accumulating=True)
    np.testing.assert_array_equal(trace[:, 0], [0.0, 0.0, 1.0])


@pytest.mark.parametrize("n_envs", [1, 2])
def test_double_q_update_by_hand(n_envs):
    """The coin (run 0: 0.2, table A learns; run 1: 0.7, table B) and the other table's value at the
    learning table's greedy action of the next state."""
    learner = learners.make("double_q", Shape(S, A, n_envs))
    assert learner.draws == 1 and learner.writes_once
    agent = _agent()
    state = learner.init(jnp.zeros((S, R, A)))
    a = jnp.zeros((S, R, A)).at[1, :, 2].set(1.0).at[2].set(jnp.array([0.0, 2.0, 1.0]))
    b = jnp.zeros((S, R, A)).at[1, :, 2].set(0.6).at[2].set(jnp.array([3.0, 0.5, 0.0]))
    state = state._replace(q=(a + b) * 0.5, a=a, b=b)
    cursor = learner.start(state, jnp.full((n_envs, R), 1, jnp.int32))
    u = jnp.broadcast_to(jnp.array([0.2, 0.7])[:, None], (n_envs, R, 1))
    tr = _transition(n_envs, 1, 2, -0.5, 0.9, 2, u=u)
    new, cursor, written = learner.update(state, cursor, tr, agent, _learn(n_envs))
    chex.assert_shape([new.q, new.a, new.b], (S, R, A))
    # run 0: A(2) is greatest at action 1, B(2, 1) = 0.5: A(1, 2) = 1 + 0.5 (-0.5 + 0.45 - 1) = 0.475
    # run 1: B(2) is greatest at action 0, A(2, 0) = 0: B(1, 2) = 0.6 + 0.5 (-0.5 - 0.6) = 0.05
    np.testing.assert_allclose(new.a[1, :, 2], [0.475, 1.0], rtol=1e-6)
    np.testing.assert_allclose(new.b[1, :, 2], [0.6, 0.05], rtol=1e-6)
    np.testing.assert_allclose(new.q[1, :, 2], [0.5375, 0.525], rtol=1e-6)  # the mean of the two
    np.testing.assert_array_equal(new.q, (new.a + new.b) * 0.5)
    np.testing.assert_array_equal(cursor.greedy, 0)  # state 2 on A + B: [3, 2.5, 1]
    np.testing.assert_array_equal(learner.greedy(new), np.argmax(np.asarray(new.a + new.b), -1))
    if n_envs == 1:
        np.testing.assert_array_equal([written.s, written.before, written.after], [[1, 1], [2, 2], [2, 2]])
    else:
        assert written is None


def test_double_q_follows_a_plain_loop_over_random_transitions():
    """300 random transitions (coins, terminations, next states) through the jitted update equal a
    float64 NumPy double Q-learning, entry by entry."""
    rng = np.random.default_rng(0)
    learner = learners.make("double_q", Shape(S, A, 1))
    agent = _agent(alpha=0.3)
    state, update = learner.init(jnp.zeros((S, R, A))), jax.jit(learner.update)
    tables = np.zeros((2, S, R, A))  # A and B
    s = rng.integers(0, S, (1, R))
    cursor = learner.start(state, jnp.asarray(s, jnp.int32))
    for _ in range(300):
        a, s_next = rng.integers(0, A, (1, R)), rng.integers(0, S, (1, R))
        r, discount = rng.normal(size=(1, R)), np.where(rng.random((1, R)) < 0.1, 0.0, 0.9)
        u = rng.random((1, R, 1))
        tr = Transition(*(jnp.asarray(x, dtype) for x, dtype in ((s, jnp.int32), (a, jnp.int32), (r, jnp.float32),
                        (discount, jnp.float32), (s_next, jnp.int32), (u, jnp.float32))))
        state, cursor, _ = update(state, cursor, tr, agent, _learn(1))
        for run in range(R):
            learns = 0 if u[0, run, 0] < np.float32(0.5) else 1
            mine, other = tables[learns, :, run], tables[1 - learns, :, run]
            x, y, nx = s[0, run], a[0, run], s_next[0, run]
            mine[x, y] += 0.3 * (r[0, run] + discount[0, run] * other[nx, np.argmax(mine[nx])] - mine[x, y])
        s = s_next
    np.testing.assert_allclose(state.a, tables[0], atol=1e-6)
    np.testing.assert_allclose(state.b, tables[1], atol=1e-6)
    assert np.count_nonzero(tables[0]) > 0.8 * tables[0].size  # the comparison is not between empty tables


@pytest.mark.parametrize("n_envs", [1, 2])
def test_expected_sarsa_update_by_hand(n_envs):
    """The next state's value is p max + (1 - p) mean of its row, p the probability of acting greedily."""
    learner = learners.make("expected_sarsa", Shape(S, A, n_envs))
    agent = _agent()
    state = learner.init(jnp.zeros((S, R, A)))
    q = jnp.zeros((S, R, A)).at[1, :, 2].set(1.0).at[2, 0].set(jnp.array([0.0, 2.0, 1.0]))
    state = state._replace(q=q.at[2, 1].set(jnp.array([3.0, 0.0, 0.0])))
    cursor = learner.start(state, jnp.full((n_envs, R), 1, jnp.int32))
    tr = _transition(n_envs, 1, 2, -0.5, 0.9, 2, p_greedy=jnp.array([0.7, 0.4]))
    new, cursor, written = learner.update(state, cursor, tr, agent, _learn(n_envs))
    # run 0: v = 0.7 * 2 + 0.3 * 1 = 1.7, Q = 1 + 0.5 (-0.5 + 0.9 * 1.7 - 1) = 1.015
    # run 1: v = 0.4 * 3 + 0.6 * 1 = 1.8, Q = 1 + 0.5 (-0.5 + 0.9 * 1.8 - 1) = 1.06
    np.testing.assert_allclose(new.q[1, :, 2], [1.015, 1.06], rtol=1e-6)
    assert np.count_nonzero(np.asarray(new.q - state.q)) == 2
    np.testing.assert_array_equal(cursor.greedy, [[1, 0]] * n_envs)
    if n_envs == 1:
        np.testing.assert_array_equal([written.s, written.before, written.after], [[1, 1], [2, 2], [2, 2]])
    # Without exploration the value is the max, bit for bit.
    from aquajax.learners import expected_sarsa

    rows = state.q[2][None]
    np.testing.assert_array_equal(expected_sarsa.expected_value(rows, jnp.ones((R,))), np.max(rows, -1))


@pytest.mark.parametrize("n_envs", [1, 2])
def test_dyna_q_update_by_hand(n_envs):
    """Two real steps with 2 planning updates each: the model keeps each pair's last outcome and the
    list the pairs seen; the planning draws pick the pairs by their place in the list."""
    learner = learners.make("dyna_q", Shape(S, A, n_envs), {"planning_steps": 2})
    assert learner.draws == 2 and not learner.writes_once
    agent = _agent()
    state = _tables(learner, agent)
    cursor = learner.start(state, jnp.full((n_envs, R), 1, jnp.int32))
    u = jnp.broadcast_to(jnp.array([0.1, 0.9]), (n_envs, R, 2))
    # Step 1, pair (1, 2) to state 2: Q-learning's 1.15 (run 0) and 0.25 (run 1), then twice
    # toward the model's target, -0.5 + 0.9 * 2 = 1.3: 1.225, 1.2625; run 1's -0.5: -0.125, -0.3125.
    state, cursor, _ = learner.update(state, cursor, _transition(n_envs, 1, 2, -0.5, 0.9, 2, u=u), agent,
                                      _learn(n_envs))
    np.testing.assert_allclose(state.q[1, :, 2], [1.2625, -0.3125], rtol=1e-6)
    np.testing.assert_array_equal(state.seen, [[1, 1]])  # identical envs on one pair: listed once
    np.testing.assert_array_equal(state.next[1, :, 2], [2, 2])
    np.testing.assert_allclose(state.reward[1, :, 2], -0.5)
    # Step 2, pair (2, 0) to state 3 with reward 0: its real update and its planning one leave 0,
    # the draw 0.1 picks (1, 2) again: run 0 1.2625 -> 1.28125, run 1 -0.3125 -> -0.40625.
    state, cursor, _ = learner.update(state, cursor, _transition(n_envs, 2, 0, 0.0, 0.9, 3, u=u), agent,
                                      _learn(n_envs))
    np.testing.assert_allclose(state.q[1, :, 2], [1.28125, -0.40625], rtol=1e-6)
    np.testing.assert_array_equal(state.q[2, :, 0], 0.0)
    np.testing.assert_array_equal(state.seen, [[2, 2]])
    np.testing.assert_array_equal(state.pairs[:3], [[1 * A + 2] * R, [2 * A + 0] * R, [0, 0]])  # s * A + a
    assert np.count_nonzero(np.asarray(state.next) >= 0) == 2 * R  # the model knows those two pairs alone


def test_several_envs_on_one_entry_move_it_by_their_mean_step():
    """Two envs of run 0 write Q(1, 2) with TD errors 0.3 and -1.5 (their next states differ): the
    entry moves by alpha times their mean, for every learner that makes one write per env."""
    for name in ("expected_sarsa", "dyna_q", "q_lambda"):
        learner = learners.make(name, Shape(S, A, 2), {"planning_steps": 0} if name == "dyna_q" else {})
        agent = _agent()
        state = _tables(learner, agent)
        s = jnp.ones((2, R), jnp.int32)
        tr = Transition(s=s, a=jnp.full((2, R), 2), r=jnp.full((2, R), -0.5), discount=jnp.full((2, R), 0.9),
                        s_next=jnp.array([[2, 3], [3, 3]]), p_greedy=jnp.ones((R,)))
        new, _, _ = learner.update(state, learner.start(state, s), tr, agent, _learn(2))
        # run 0: 1 + 0.5 * (0.3 - 1.5) / 2 = 0.7; run 1: both envs -1.5: 0.25
        np.testing.assert_allclose(new.q[1, :, 2], [0.7, 0.25], rtol=1e-6, err_msg=name)


# ----------------------------------------------------------------------------- in the trainer


def _runs():
    """4 runs of the trainer's short cage setup: run 1 never explores, runs 2 and 3 have lambda 0.8;
    a run stops after an episode that changed no greedy action."""
    static, params = _setup(episodes=20, chunk=10, patience=1)
    batch = _batch(params, 4)
    agent = batch.agent._replace(eps0=jnp.array([0.9, 0.0, 0.9, 0.9]),
                                 learner={"trace_decay": jnp.array([0.0, 0.0, 0.8, 0.8])})
    return static, batch._replace(agent=agent), jax.random.split(jax.random.PRNGKey(5), 4)


_TRAINED = {}


def _trained(name, options=()):
    """The jitted init and run_chunk of learner ``name`` on :func:`_runs`, and its ``train`` result
    (2 chunks), compiled once per learner for the tests below."""
    if (name, options) not in _TRAINED:
        static, params, keys = _runs()
        init, run_chunk, fn = train.make_train(static._replace(learner=name, learner_options=options))
        _TRAINED[name, options] = jax.jit(init), jax.jit(run_chunk), jax.jit(fn)(keys, params)
    return _TRAINED[name, options]


def _same(a, b):
    for x, y in zip(jax.tree_util.tree_leaves(a), jax.tree_util.tree_leaves(b), strict=True):
        np.testing.assert_array_equal(x, y)


def test_learners_reduce_to_q_learning_bit_for_bit():
    """q_lambda with lambda 0, expected_sarsa without exploration and dyna_q without planning train
    Q-learning's tables, policy changes and stopping episodes exactly; with lambda 0.8 and with
    exploration they do not."""
    ref, ref_log = _trained("q_learning")[2]
    q_ref = np.asarray(train.tables(ref))
    episodes = np.asarray(ref.episode)
    assert episodes.min() < 10 and episodes.max() == 20  # the stopping rule stopped some runs, not all
    assert np.count_nonzero(q_ref[0]) > 50
    cases = {("q_lambda", ()): [0, 1], ("expected_sarsa", ()): [1], ("dyna_q", (("planning_steps", 0),)): [0, 1, 2, 3]}
    for (name, options), equal in cases.items():
        state, log = _trained(name, options)[2]
        q = np.asarray(train.tables(state))
        for r in range(4):
            changes = np.array_equal(log.policy_changes[:, r], ref_log.policy_changes[:, r])
            same = np.array_equal(q[r], q_ref[r]) and changes
            assert same == (r in equal), (name, r)
        np.testing.assert_array_equal(np.asarray(state.episode)[equal], episodes[equal])


@pytest.mark.parametrize("name", ["q_lambda", pytest.param("double_q", marks=pytest.mark.slow), "expected_sarsa",
                                  pytest.param("dyna_q", marks=pytest.mark.slow)])  # double_q 18 s, dyna_q 26 s
def test_each_learner_resumes_and_splits_bit_for_bit(name):
    """run_chunk twice, its state through the host between (as a checkpoint), equals train's two
    chunks; every leaf of the learner's state has the run axis second, so the batch split in halves
    (each padded to the batch's size), trained and joined gives the same runs again."""
    _, params, keys = _runs()
    init, run_chunk, (whole, logs) = _trained(name)
    first, log1 = run_chunk(init(keys, params), params)
    first = jax.tree_util.tree_map(lambda x: jnp.asarray(np.asarray(x)), first)
    second, log2 = run_chunk(first, params)
    _same(second, whole)
    np.testing.assert_array_equal(np.concatenate([log1.policy_changes, log2.policy_changes]), logs.policy_changes)
    for leaf in jax.tree_util.tree_leaves(whole.learner):
        assert leaf.shape[1] == 4, name
    devices = jax.devices()[:1] * 2
    parts = [runner.select_runs(run_chunk(runner.pad_runs(s, 4), runner.pad_runs(p, 4))[0], slice(0, 2))
             for s, p in zip(runner.split_runs(first, devices), runner.split_runs(params, devices), strict=True)]
    _same(runner.join_runs(parts), second)
    q = np.asarray(train.tables(whole))
    assert not np.array_equal(q[2], q[3]) and np.count_nonzero(q[0]) > 50  # seeds differ; the tables learnt


def test_double_q_trains_and_its_greedy_table_reads_the_sum():
    state, logs = _trained("double_q")[2]
    tables = state.learner
    assert not np.array_equal(tables.a, tables.b)  # the coin shared the updates out
    assert np.count_nonzero(np.asarray(tables.a - tables.b)) > 50
    np.testing.assert_array_equal(tables.q, (tables.a + tables.b) * 0.5)
    learner = train.make_learner(_runs()[0]._replace(learner="double_q"))
    np.testing.assert_array_equal(learner.greedy(tables), np.argmax(np.asarray(tables.a + tables.b), -1))
    assert np.all(np.asarray(logs.policy_changes)[0] > 0)  # the first episode changed greedy actions


@pytest.mark.slow  # about 25 s of compilation for the four: make test-all
@pytest.mark.parametrize("name", ["q_lambda", "double_q", "expected_sarsa", "dyna_q"])
def test_each_learner_trains_with_several_envs_per_run(name):
    static, params = _setup(episodes=6, chunk=6, n_envs=3)
    keys = jax.random.split(jax.random.PRNGKey(2), 2)
    fn = jax.jit(train.make_train(static._replace(learner=name))[2])
    batch = _batch(params, 2)
    batch = batch._replace(agent=batch.agent._replace(learner={"trace_decay": jnp.full((2,), 0.8)}))
    state, logs = fn(keys, batch)
    again, _ = fn(keys, batch)
    _same(state, again)
    q = np.asarray(train.tables(state))
    assert train.stop_memory(static._replace(learner=name)) == "table"
    assert np.count_nonzero(q[0]) > 30 and not np.array_equal(q[0], q[1])
    assert np.all(np.asarray(logs.env_steps) == 3 * static.max_steps)


# ----------------------------------------------------------------------------- their settings


def test_learner_settings_reach_the_trainer_and_the_outputs():
    from aquajax import config

    setup = config.resolve(config.compose(["learner=q_lambda", "learner.trace_length=48"]))
    assert setup.static.learner_options == (("traces", "replacing"), ("trace_length", 48))
    assert float(setup.params.agent.learner["trace_decay"]) == pytest.approx(0.8)
    described = config.describe(setup)
    assert described["learner_settings"] == {"traces": "replacing", "trace_length": 48, "trace_decay": 0.8}
    assert "trace_decay" not in described["agent"]
    dyna = config.resolve(config.compose(["learner=dyna_q", "learner.planning_steps=10"]))
    assert dyna.static.learner_options == (("planning_steps", 10),) and train.make_learner(dyna.static).draws == 10
    plain = config.resolve(config.compose(["learner=q_learning"]))
    assert plain.static.learner_options == () and "learner_settings" not in config.describe(plain)
    assert plain.params.agent.learner == {}


def test_a_grid_sweeps_lambda_in_one_call():
    from aquajax import config

    overrides = ["learner=q_lambda", "train.seeds=2", "+grid={learner.trace_decay: [0, 0.9]}"]
    setup = config.resolve(config.compose(overrides))
    params, _, points = config.batch(setup)
    np.testing.assert_allclose(params.agent.learner["trace_decay"], [0.0, 0.0, 0.9, 0.9])
    assert points == [{"learner.trace_decay": 0.0}, {"learner.trace_decay": 0.9}]
    with pytest.raises(ValueError, match=r"^grid.learner.trace_decay is not a setting of learner=q_learning; its "
                                         r"settings: \[\]$"):
        config.resolve(config.compose(["learner=q_learning", "+grid={learner.trace_decay: [0, 0.9]}"]))


def test_bad_learner_settings_fail_in_one_line(caplog):
    from aquajax import config

    with pytest.raises(ValueError, match=r"^learner.trace_decay=1.5 is out of range; allowed: \[0, 1\]$"):
        train.check_agent(_setup()[1].agent._replace(learner={"trace_decay": jnp.float32(1.5)}), "q_lambda")
    with pytest.raises(ValueError, match=r"^learner.traces='dutch' is unknown; allowed: \['accumulating', "):
        config.resolve(config.compose(["learner=q_lambda", "learner.traces=dutch"]))
    unset = config.resolve(config.compose(["learner=q_lambda", "learner.trace_length=null"]))
    assert dict(unset.static.learner_options)["trace_length"] == 32  # null: the module's default
    config.resolve(config.compose(["learner=q_lambda", "learner.trace_decay=0.95"]))
    assert any("learner.trace_length=32 drops traces up to (gamma lambda)^K = 0.19" in r.getMessage()
               for r in caplog.records)


# ----------------------------------------------------------------------------- a learner of one's own

NEW_LEARNER = '''"""Q-learning whose step is alpha times learner.step_scale (one value per run) toward a target
with a reward bonus of learner.bonus (static): a learner with settings of its own, for the test."""

from typing import NamedTuple

import jax
import jax.numpy as jnp

from aquajax.learners.base import Learner, Setting, epsilon_greedy_act, greedy_after, greedy_cursor
from aquajax.ranges import at_least, within
from aquajax.tabular import kernels, qlearning, table

LABEL = "scaled Q"
SETTINGS = {"step_scale": Setting(1.0, within(0, 1, "(]"), per_run=True), "bonus": Setting(0.0, at_least(0))}


class Tables(NamedTuple):
    q: jax.Array  # (S, R, A)


def make(shape, bonus):
    if shape.n_envs != 1:
        raise ValueError("learner=scaled_q trains one env per run")

    def update(state, cursor, tr, agent, learn):
        q, n_runs = state.q.reshape(-1), state.q.shape[1]
        best_next = kernels.row_argmax_max(table.rows(q, tr.s_next, shape.n_actions))[1]
        target = qlearning.td_target(tr.r + bonus, tr.discount, best_next)
        index = table.entry(tr.s, tr.a, shape.n_actions, n_runs)
        q_sa = q.at[index].get(mode="promise_in_bounds")
        step = agent.alpha * agent.learner["step_scale"]
        q = table.set_entries(q, index[0], jnp.where(learn, q_sa + step * (target - q_sa), q_sa)[0])
        greedy_next, _ = greedy_after(q, tr, shape.n_actions)
        return Tables(q=q.reshape(state.q.shape)), cursor._replace(greedy=greedy_next), None

    return Learner(init=Tables, start=lambda state, s0: greedy_cursor(state.q, s0, shape.n_actions, 1),
                   act=epsilon_greedy_act(shape), update=update, greedy=lambda state: table.greedy(state.q),
                   writes_once=False)
'''


@pytest.mark.e2e
def test_a_new_learner_with_settings_of_its_own_is_one_module_and_one_yaml(tmp_path, monkeypatch):
    """In a copy of the package and conf/, add one module and one yaml: the learner trains, its
    per-run setting varies in a grid, its static one reaches make, its ranges and label are its own."""
    import json
    import shutil
    from pathlib import Path

    import commands

    root, copy = Path(__file__).resolve().parents[1], tmp_path / "checkout"
    shutil.copytree(root / "aquajax", copy / "aquajax", ignore=shutil.ignore_patterns("__pycache__"))
    shutil.copytree(root / "conf", copy / "conf")
    (copy / "aquajax" / "learners" / "scaled_q.py").write_text(NEW_LEARNER)
    (copy / "conf" / "learner" / "scaled_q.yaml").write_text("# Q-learning with a scaled step (the test's)\nname: "
                                                             "scaled_q\n")
    monkeypatch.setenv("PYTHONPATH", str(copy))
    tiny = ["learner=scaled_q", "train.episodes=30", "train.chunk=15", "train.seeds=2", "baselines=[]",
            "output.figures=false", "output.progress=false", "reference.last_day=57"]
    out = tmp_path / "run"
    proc = commands.run("aquajax.commands.train", [*tiny, "learner.bonus=0.01", "+grid={learner.step_scale: [0.5, 1]}",
                                                    f"hydra.run.dir={out}"], tmp_path)
    assert proc.returncode == 0, proc.stderr
    points = [json.loads((out / f"point_00{i}" / "metrics.json").read_text()) for i in (0, 1)]
    assert [p["point"] for p in points] == [{"learner.step_scale": 0.5}, {"learner.step_scale": 1.0}]
    assert [p["settings"]["learner_settings"] for p in points] == [{"bonus": 0.01, "step_scale": s} for s in (0.5, 1)]
    assert points[0]["mape"]["per_seed"] != points[1]["mape"]["per_seed"]
    bad = commands.run("aquajax.commands.train", [*tiny, "learner.step_scale=0", f"hydra.run.dir={tmp_path / 'bad'}"],
                       tmp_path)
    assert bad.returncode == 2 and bad.stderr.strip() == ("aquajax-train: error: learner.step_scale=0.0 is out of "
                                                         "range; allowed: (0, 1]")
    one = commands.run("aquajax.commands.train", [*tiny, f"hydra.run.dir={tmp_path / 'one'}", "baselines=[constant]"],
                       tmp_path)
    assert one.returncode == 0 and "scaled Q (2 seeds)" in one.stdout + one.stderr
