"""A run's result does not depend on the batch it trains in: its size, its position, the devices.

XLA:CPU expands ``exp``/``log`` of 1, 2, 4, 8 or 16 floats into its own polynomials and leaves other
vector widths to the C library, which rounds differently (aquajax.sim.exactmath). In the trainer the
exploration probability of a batch of 5, 6, 11, 13 or 14 runs per device was such a vector: one ulp
there moved an explored action once in about 10^4 run-episodes, and the run went another way.
"""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from aquajax import config
from aquajax.sim import exactmath
from aquajax.training import runner, train

WIDTHS = (1, 3, 5, 6, 7, 8, 11, 13, 16)


def _per_element(fn, x: np.ndarray, width: int) -> np.ndarray:
    """``fn`` applied to ``x`` cut into batches of ``width`` (one jitted call per batch)."""
    f = jax.jit(fn)
    n = len(x) // width * width
    return np.concatenate([np.asarray(f(x[i:i + width])) for i in range(0, n, width)])


@pytest.mark.parametrize("name", ["exp", "log"])
def test_exactmath_gives_the_same_bits_in_every_width(name):
    rng = np.random.default_rng(0)
    if name == "exp":
        x = np.concatenate([rng.uniform(-90, 90, 208), -np.arange(0, 3000, 10) / 1500.0])
    else:
        x = np.concatenate([rng.uniform(1e-3, 500, 208), np.exp(rng.uniform(-80, 80, 96)), [0, np.inf, -1, 1e-40]])
    x = x.astype(np.float32)[: len(x) // 16 * 16]
    xla = np.asarray(jax.jit(getattr(jnp, name))(x.reshape(-1, 8))).reshape(-1)  # XLA's own polynomial
    for width in WIDTHS:
        ours = _per_element(getattr(exactmath, name), x, width)
        np.testing.assert_array_equal(ours, xla[: len(ours)], err_msg=f"{name}, batches of {width}")
    # Derivatives are exp's and log's.
    assert float(jax.grad(exactmath.exp)(1.5)) == pytest.approx(np.exp(1.5), rel=1e-6)
    assert float(jax.grad(exactmath.log)(2.5)) == pytest.approx(0.4, rel=1e-6)


# Run 238 of split(PRNGKey(0), .): with jnp.exp, its episode 143 explored another action at step 146 in a
# batch of 5 runs per device (or at positions 8-12 of 13) than alone; from there on its table differed.
RUN, EPISODES = 238, 150


@pytest.fixture(scope="module")
def tank():
    cfg = config.compose(["system=tank", "mdp=tuned", "agent.eps0=0.9", "agent.t_eps=1500",
                          f"train.episodes={EPISODES}", f"train.seeds={RUN + 1}", "baselines=[]"])
    setup = config.resolve(cfg)
    params, keys, _ = config.batch(setup)

    def fit(rows, n_devices):
        rows = jnp.asarray(rows)
        batch = jax.tree_util.tree_map(lambda x: x[rows], params)
        result = runner.fit(setup.static, batch, keys[rows], progress=False, devices=jax.devices()[:n_devices])
        return np.asarray(train.tables(result.state))

    return fit, fit([RUN], 1)[0]


@pytest.mark.slow  # 2-5 minutes on 2 cores: make test-all
@pytest.mark.parametrize("size, position, n_devices", [(3, 2, 1), (13, 10, 1), (13, 4, 2), (10, 6, 2)])
def test_a_tank_run_gets_the_table_it_gets_alone(tank, size, position, n_devices):
    """The run alone, and inside batches of 3 and 13 at several positions, on one device and split
    over two (13 runs: 7 per device, padded to 14; 10 runs: 5 per device), trains the same table."""
    assert len(jax.devices()) >= n_devices  # tests/conftest.py makes 2 host devices
    fit, alone = tank
    others = list(range(0, RUN, 19))[: size - 1]
    rows = others[:position] + [RUN] + others[position:]
    np.testing.assert_array_equal(fit(rows, n_devices)[position], alone)
