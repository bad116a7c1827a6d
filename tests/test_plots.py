"""Figures: what the policy-improvement figure draws."""

from types import SimpleNamespace

import matplotlib.pyplot as plt
import numpy as np

from aquajax import plots


def test_policy_figure_draws_every_tenth_of_a_window_and_each_seeds_last_episode():
    rng = np.random.default_rng(0)
    episodes = np.array([30000, 21234])
    changes = rng.integers(0, 50, size=(2, 30000)).astype(np.int32)
    fig = plots.policy_figure(SimpleNamespace(episodes=episodes, policy_changes=changes))
    seed0, seed1, mean = fig.axes[0].get_lines()
    window = 30000 // 150
    assert len(mean.get_xdata()) == 30000 // (window // 10) + 1  # episodes 1, 21, ..., 29981 and 30000
    assert seed0.get_xdata()[-1] == 30000 and seed1.get_xdata()[-1] == 21234
    # a drawn point is the trailing mean over the window up to that episode
    x = int(seed1.get_xdata()[-1])
    np.testing.assert_allclose(seed1.get_ydata()[-1], changes[1, x - window:x].mean())
    plt.close(fig)
