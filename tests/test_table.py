"""aquajax.tabular.table: the (S, R, A) layout of a batch's tables, its reads and its writes."""

import jax.numpy as jnp
import numpy as np
import pytest

from aquajax.tabular import kernels, table

S, R, A = 5, 3, 4


def _q():
    return jnp.arange(S * R * A, dtype=jnp.float32).reshape(S, R, A)


def test_init_and_per_run_layout():
    q = table.init(S, A, jnp.array([False, False, False, True]), jnp.array([0.0, 1.0, 2.0]), jnp.array([0.5] * 3))
    assert q.shape == (S, R, A)
    tables = np.asarray(table.per_run(q))  # (R, S, A)
    np.testing.assert_array_equal(tables[1, 2], [1.0, 1.0, 1.0, 1.5])
    np.testing.assert_array_equal(tables[2, 4], [2.0, 2.0, 2.0, 2.5])


def test_rows_and_entries_index_the_same_values():
    q = _q()
    s = jnp.array([[4, 0, 2], [1, 1, 3]])  # (E=2, R)
    rows = np.asarray(table.rows(q.reshape(-1), s, A))
    assert rows.shape == (2, R, A)
    for e in range(2):
        for r in range(R):
            np.testing.assert_array_equal(rows[e, r], q[s[e, r], r])
    a = jnp.array([[3, 1, 0], [2, 2, 1]])
    flat = q.reshape(-1)[table.entry(s, a, A, R)]
    np.testing.assert_array_equal(flat, np.take_along_axis(rows, np.asarray(a)[..., None], -1)[..., 0])


def test_scatter_mean_averages_writes_to_one_entry():
    q = jnp.zeros(S * R * A)
    s = jnp.array([[1, 2, 0], [1, 3, 0]])  # runs 0 and 2: both envs write the same entry
    index = table.entry(s, jnp.zeros_like(s), A, R)
    value = jnp.array([[1.0, 2.0, 4.0], [3.0, 5.0, 8.0]])
    mask = jnp.array([[True, True, True], [True, True, False]])
    out, counts = table.scatter_mean(q, jnp.zeros_like(q), index, value, mask)
    out = np.asarray(out).reshape(S, R, A)
    assert out[1, 0, 0] == 2.0  # mean of 1 and 3
    assert out[2, 1, 0] == 2.0 and out[3, 1, 0] == 5.0  # different entries: each its own
    assert out[0, 2, 0] == 4.0  # the masked write does not count
    assert np.count_nonzero(out) == 4 and not np.any(counts)  # the scratch is cleared


def test_per_state_arrays_and_greedy():
    memory = jnp.zeros(S * R, jnp.int32)
    s = jnp.array([4, 0, 4])
    memory = table.scatter(memory, s, jnp.array([7, 8, 9]))
    np.testing.assert_array_equal(table.gather(memory, s), [7, 8, 9])
    assert np.asarray(memory).reshape(S, R)[4, 2] == 9
    q = _q().at[2, 1, 0].set(1e6)
    greedy = np.asarray(table.greedy(q))
    assert greedy.shape == (S, R) and greedy[2, 1] == 0 and greedy[0, 0] == A - 1


@pytest.mark.parametrize("n_actions", [2, 6, 11, 49, kernels.REDUCE_FROM + 6])
def test_row_argmax_max_chains_and_reductions(n_actions):
    """The unrolled chains (below REDUCE_FROM) and XLA's reductions give numpy's argmax (first
    index among ties) and max, over any axis."""
    q = np.random.default_rng(n_actions).integers(0, 4, size=(5, 7, n_actions)).astype(np.float32)  # ties
    for axis in (-1, 0):
        arg, best = kernels.row_argmax_max(jnp.asarray(q), axis)
        np.testing.assert_array_equal(arg, np.argmax(q, axis))
        np.testing.assert_array_equal(best, np.max(q, axis))
        np.testing.assert_array_equal(kernels.row_argmax(jnp.asarray(q), axis), np.argmax(q, axis))
    np.testing.assert_array_equal(kernels.row_max(jnp.asarray(q)), np.max(q, -1))
