"""The runner: the run axis of a batch (split, pad, select, join), parts over devices, pinned processes."""

import os

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from aquajax.training import devices, runner
from tests.test_train import _setup


def _runs(n):
    """``n`` runs of one setup, each with its own alpha, patience and key: they stop at different episodes."""
    static, params = _setup(episodes=60, chunk=10, patience=3)
    batch = jax.tree_util.tree_map(lambda x: jnp.broadcast_to(x, (n,) + jnp.shape(x)), params)
    agent = batch.agent._replace(alpha=jnp.linspace(0.1, 0.5, n), eps0=jnp.linspace(0.0, 0.9, n),
                                 stop_patience=jnp.arange(n) % 3 + 1.0)
    return static, batch._replace(agent=agent), jax.random.split(jax.random.PRNGKey(3), n)


def _assert_same(a, b):
    for x, y in zip(jax.tree_util.tree_leaves(a), jax.tree_util.tree_leaves(b), strict=True):
        np.testing.assert_array_equal(x, y)


def test_shares_cover_every_run_once():
    parts = runner.shares(7, 3)
    assert [p.tolist() for p in parts] == [[0, 3, 6], [1, 4], [2, 5]]


def test_split_pad_select_join_follow_each_leafs_run_axis():
    static, params, keys = _runs(3)
    from aquajax.training import train

    state = jax.jit(train.make_train(static)[0])(keys, params)
    S, A = static.grid.n_states, static.env.n_actions
    padded = runner.pad_runs(state, 4)
    assert padded.learner.q.shape == (S, 4, A) and padded.episode.shape == (4,)
    np.testing.assert_array_equal(padded.learner.q[:, 3], state.learner.q[:, 2])  # the last run repeated
    halves = runner.split_runs(padded, jax.devices()[:1] * 2)
    assert halves[0].learner.greedy.shape == (S, 2) and halves[1].key.shape == (2, 2)
    _assert_same(runner.join_runs(halves), padded)
    _assert_same(runner.select_runs(padded, slice(0, 3)), state)
    back = runner.place_runs(state, jnp.asarray([1]), runner.select_runs(padded, slice(3, 4)))
    np.testing.assert_array_equal(back.learner.q[:, 1], state.learner.q[:, 2])


@pytest.mark.e2e
@pytest.mark.skipif(not hasattr(os, "sched_setaffinity"), reason="needs os.sched_setaffinity")
def test_runs_trained_in_two_pinned_processes_equal_one_call(tmp_path):
    static, params, keys = _runs(5)
    alone = runner.fit(static, params, keys, progress=False)
    shared = runner.fit(static, params, keys, progress=False, processes=2, checkpoint=tmp_path / "c.npz")
    assert len(set(np.asarray(alone.state.episode).tolist())) > 1  # runs stopped at different episodes
    _assert_same(shared.state, alone.state)
    np.testing.assert_array_equal(shared.policy_changes, alone.policy_changes)
    np.testing.assert_array_equal(shared.env_steps, alone.env_steps)
    assert list(tmp_path.iterdir()) == []  # the shares' checkpoints are gone once training is complete


@pytest.mark.e2e
@pytest.mark.skipif(not hasattr(os, "sched_setaffinity"), reason="needs os.sched_setaffinity")
def test_pinned_processes_stop_on_request_and_resume_bit_for_bit(tmp_path):
    static, params, keys = _runs(4)
    static = static._replace(episodes=80)
    whole = runner.fit(static, params, keys, progress=False)
    with pytest.raises(runner.Interrupted):
        runner.fit(static, params, keys, progress=False, processes=2, checkpoint=tmp_path / "c.npz",
                   should_stop=lambda: True)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["c.share0of2.npz", "c.share1of2.npz"]
    resumed = runner.fit(static, params, keys, progress=False, processes=2, checkpoint=tmp_path / "c.npz")
    _assert_same(resumed.state, whole.state)


def test_process_count_follows_the_environment(monkeypatch):
    monkeypatch.delenv(runner.ENV, raising=False)
    monkeypatch.setattr(devices, "core_count", lambda: 1)  # one core: train in this process
    assert runner.process_count(10) == 1
    monkeypatch.setattr(devices, "core_count", lambda: 3)  # one pinned process per core
    assert runner.process_count(10) == 3 and runner.process_count(2) == 2  # at most one per run
    monkeypatch.setenv(runner.ENV, "1")
    assert runner.process_count(10) == 1
    monkeypatch.setenv(runner.ENV, "two")
    with pytest.raises(ValueError, match="AQUAJAX_WORKERS='two' must be a whole number >= 1"):
        runner.process_count(10)


def _placement(item: int) -> tuple[int, list[int], int]:
    import jax

    return item, sorted(os.sched_getaffinity(0)), len(jax.devices())


@pytest.mark.e2e
@pytest.mark.skipif(not hasattr(os, "sched_setaffinity"), reason="needs os.sched_setaffinity")
def test_calls_shared_over_pinned_processes_keep_their_order_one_core_one_device_each():
    """The study's baselines are placed so (aquajax.experiment.study.shared_baselines)."""
    found = runner.map_in_processes(_placement, list(range(5)), 2)
    assert [item for item, _, _ in found] == list(range(5))
    assert all(len(cores) == 1 and n_devices == 1 for _, cores, n_devices in found)
    assert runner.map_in_processes(_placement, [7], 2)[0][0] == 7  # one item: in this process
