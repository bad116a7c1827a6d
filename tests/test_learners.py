"""The learner interface: Q-learning's functions alone, on hand-computed transitions (chex shapes)."""

import chex
import jax.numpy as jnp
import numpy as np
import pytest

from aquajax import learners
from aquajax.learners import AgentParams, Shape, Transition

S, A, R = 4, 3, 2


def _agent(alpha=0.5, gamma=0.9):
    values = (alpha, gamma, 0.9, 100.0, 0.0, 0.0, 0.0)
    return AgentParams(*[jnp.full((R,), x, jnp.float32) for x in values])


def _tables(learner, agent):
    state = learner.init(agent, jnp.array([False, False, True]))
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
    with pytest.raises(ValueError, match=r"unknown learner 'dqn'; allowed: \['q_learning'\]"):
        learners.make("dqn", Shape(S, A, 1))


def test_every_learner_module_has_its_config_file():
    """Adding a learner is one module and one config file: the two lists are the same."""
    from aquajax import config

    files = sorted(p.stem for p in (config.conf_dir() / "learner").glob("*.yaml"))
    assert files == list(learners.NAMES) and "q_learning" in files
