import chex
import jax.numpy as jnp
import numpy as np
import pytest

from aquajax import config
from aquajax.tabular import policy
from aquajax.tabular.discretise import Discretiser

GRID = Discretiser(dw=10.0, dt=7, w_min=5.0, n_wbins=4, n_tbins=2)


def _table():
    """2 time bins x 4 weight bins, 3 actions, all 0 at the start; training reached two states of
    time bin 0: weight bin 1 (actions 0 and 2 tried) and weight bin 3 (action 0 tried)."""
    q = np.zeros((GRID.n_states, 3), np.float32)
    q[1] = [-5.0, 0.0, -3.0]  # action 1 never tried: it keeps its initial 0, above both tried values
    q[3] = [-1.0, 0.0, 0.0]
    return jnp.asarray(q), jnp.zeros_like(jnp.asarray(q))


def test_untried_actions_are_never_deployed_and_unvisited_states_borrow_the_nearest():
    q, q0 = _table()
    actions = policy.deployed(q, q0, GRID, "nearest")
    chex.assert_shape(actions, (GRID.n_states,))
    chex.assert_type(actions, jnp.int32)
    # time bin 0: w1 its best tried action (2), w3 its only tried one (0); w0 borrows w1's;
    # w2 lies one bin from w1 and from w3 and takes the lighter's (w1: 2)
    assert actions[:4].tolist() == [2, 2, 2, 0]
    # time bin 1 saw nothing: the table's argmax (the first of equal values)
    assert actions[4:].tolist() == [0, 0, 0, 0]


def test_argmax_rule_is_the_plain_argmax():
    q, q0 = _table()
    np.testing.assert_array_equal(policy.deployed(q, q0, GRID, "argmax"), jnp.argmax(q, axis=-1))
    assert int(policy.deployed(q, q0, GRID, "argmax")[1]) == 1  # the untried action wins the argmax
    assert int(policy.deployed(q, q0, GRID, "argmax")[0]) == 0  # an unvisited state: action 0


def test_the_model_rule_deploys_tried_actions_and_the_models_elsewhere():
    q, q0 = _table()
    model = jnp.asarray([1, 1, 2, 2, 0, 1, 2, 1], jnp.int32)
    actions = policy.deployed(q, q0, GRID, "model", model)
    assert actions.tolist() == [1, 2, 2, 0, 0, 1, 2, 1]  # visited w1 and w3 of time bin 0: their best tried
    with pytest.raises(ValueError, match="needs the model's action"):
        policy.deployed(q, q0, GRID, "model")


def test_the_models_state_actions_are_the_one_step_inverse_at_each_states_middle():
    from aquajax.baselines import inverse
    from aquajax.sim import env

    setup = config.resolve(config.compose(["baselines=[]"]))
    cfg, grid, params = setup.static.env, setup.static.grid, setup.params.env
    actions = inverse.state_actions(params, cfg, grid)
    chex.assert_shape(actions, (grid.n_states,))
    for t_bin, w_bin in ((0, 0), (3, 5), (grid.n_tbins - 1, grid.n_wbins - 1)):
        t = min(t_bin * grid.dt, cfg.horizon - 1)
        w = grid.w_min + (w_bin + 0.5) * grid.dw
        state = env.EnvState(w=jnp.float32(w), t=jnp.int32(t), feed=jnp.float32(0.0))
        assert int(actions[t_bin * grid.n_wbins + w_bin]) == int(inverse.grid_action(state, params, cfg))
    assert len(set(np.asarray(actions).tolist())) > 1  # light fish are fed more than heavy ones


def test_tried_is_what_moved_from_the_initial_table():
    q, q0 = _table()
    moved = policy.tried(q, q0)
    assert moved.sum() == 3 and bool(moved[1, 0]) and bool(moved[1, 2]) and not bool(moved[1, 1])
    # a table started from another value: an entry left at it is untried
    assert not bool(policy.tried(q + 0.0, q.at[1, 0].set(7.0))[1, 1])


def test_an_unknown_rule_is_a_one_line_error():
    q, q0 = _table()
    allowed = r"\['argmax', 'nearest', 'model'\]"
    with pytest.raises(ValueError, match=rf"unknown evaluate.unvisited 'first'; allowed: {allowed}"):
        policy.deployed(q, q0, GRID, "first")
    with pytest.raises(ValueError, match="evaluate.unvisited"):
        config.resolve(config.compose(["evaluate.unvisited=first"]))


@pytest.mark.slow  # 10 s: make test-all
def test_a_trained_run_deploys_only_tried_actions_where_it_learnt():
    from aquajax.experiment import pipeline

    setup = config.resolve(config.compose(["train.episodes=30", "train.seeds=2", "baselines=[]",
                                           "evaluate.unvisited=nearest", "reference.last_day=41",
                                           "discretise.w_max=60"]))
    (result,), _ = pipeline.run(setup, progress=False)
    visited = result.tried.any(axis=-1)  # (seeds, S)
    assert visited.any() and not visited.all()
    chosen = np.take_along_axis(result.tried, result.policy[..., None], axis=-1)[..., 0]
    assert chosen[visited].all()  # every visited state deploys an action it tried
    plain = np.argmax(result.q, axis=-1)
    assert (plain[~visited] == 0).all() and (result.policy != plain).any()
