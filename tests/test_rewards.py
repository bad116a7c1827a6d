import jax.numpy as jnp
import pytest

from aquajax.sim import rewards


@pytest.mark.parametrize(
    "kind, expected",
    [
        ("l2", -(0.2**2) - 0.5 * 0.3**2),
        ("l2_l1", -(0.2**2) - 0.5 * 0.3),
        ("l1", -0.2 - 0.5 * 0.3),
    ],
)
def test_rewards_by_hand(kind, expected):
    e = rewards.tracking_error(jnp.float32(120.0), jnp.float32(100.0))
    assert float(e) == pytest.approx(0.2)
    got = rewards.reward(jnp.asarray(rewards.weights(kind)), e, jnp.float32(0.3), 0.5)
    assert float(got) == pytest.approx(expected, rel=1e-6)
    # Symmetric in the sign of the error.
    below = rewards.reward(jnp.asarray(rewards.weights(kind)), -e, jnp.float32(0.3), 0.5)
    assert float(below) == pytest.approx(expected, rel=1e-6)


def test_unknown_reward():
    with pytest.raises(ValueError, match=r"unknown reward 'l3'; allowed: \['l2', 'l2_l1', 'l1'\]"):
        rewards.weights("l3")
