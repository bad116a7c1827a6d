import jax.numpy as jnp
import numpy as np

from aquajax.evaluation import evaluate
from aquajax.sim import env, forcing, growth, reference
from aquajax.tabular import discretise, qlearning

P = growth.preset("thailand")
SHORT = reference.thailand(1, 57)  # 56 steps


def _setup():
    cfg = env.EnvConfig("cage", 4, 1, SHORT.n_steps)
    params = env.make_params(P, SHORT.weight, forcing.constant(1), env.feed_grid(4))
    grid = discretise.make(10.0, 10, SHORT.w0, 30.0, SHORT.n_steps)  # last time bin: steps 50..56
    largest_feed = jnp.arange(cfg.n_actions) == cfg.n_feed - 1
    q = qlearning.initial_table(grid.n_states, cfg.n_actions, largest_feed, 0.0, 1.0)  # always feed f = 1
    return q, params, cfg, grid


def test_rollout_follows_the_greedy_policy():
    q, params, cfg, grid = _setup()
    rollout, m = evaluate.evaluate(q, params, cfg, grid)
    np.testing.assert_array_equal(rollout.action, 3)
    np.testing.assert_allclose(rollout.f, 1.0)
    assert rollout.w.shape == (57,) and bool(jnp.all(jnp.diff(rollout.w) > 0))
    assert float(m["total_food"]) == float(jnp.sum(rollout.ration))


def test_harvest_at_last_bins_holds_the_weight():
    q, params, cfg, grid = _setup()
    full = evaluate.greedy_rollout(q, params, cfg, grid)
    harvested = evaluate.greedy_rollout(q, params, cfg, grid, harvest_at_last_bins=True)
    np.testing.assert_array_equal(harvested.w[:51], full.w[:51])  # identical up to the harvest on step 50
    np.testing.assert_array_equal(harvested.w[51:], harvested.w[50])  # then the weight is held
    np.testing.assert_array_equal(harvested.f[50:], 0.0)
    np.testing.assert_array_equal(harvested.ration[50:], 0.0)
    assert float(full.w[-1]) > float(harvested.w[-1])


def test_policy_rollout_is_the_greedy_rollout_of_its_table():
    """A table policy's rollout is the greedy rollout of any table with those greedy actions."""
    _, params, cfg, grid = _setup()
    q = jnp.asarray(np.random.default_rng(0).normal(size=(grid.n_states, cfg.n_actions)), jnp.float32)
    policy = jnp.argmax(q, axis=-1).astype(jnp.int32)
    for harvest in (False, True):
        greedy = evaluate.greedy_rollout(q, params, cfg, grid, harvest)
        follow = evaluate.policy_rollout(policy, params, cfg, grid, harvest)
        for a, b in zip(greedy, follow, strict=True):
            np.testing.assert_array_equal(np.asarray(a), np.asarray(b))
    assert len(set(np.asarray(greedy.action).tolist())) > 1  # the random table switches actions
