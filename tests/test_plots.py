"""Figures: what the policy-improvement figure draws."""

from types import SimpleNamespace

import matplotlib.pyplot as plt
import numpy as np

from aquajax.reporting import plots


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


def _result(mape):
    """A two-seed PointResult-like object of a 4-day culture, with its MAPE per seed."""
    days = 4
    w = np.array([[6.0, 7.0, 8.0, 9.0], [6.0, 6.5, 7.0, 7.5]])
    rollout = SimpleNamespace(w=w, w_ref=np.tile([6.0, 7.0, 8.0, 9.0], (2, 1)), f=np.full((2, days - 1), 0.5),
                              T=np.full((2, days - 1), 29.7))
    return SimpleNamespace(rollout=rollout, metrics={"mape": np.asarray(mape)}, baselines={})


def test_growth_title_gives_the_mean_mape_as_the_console_does():
    result = _result([2.0, 6.0])
    fig = plots.growth_figure(result, np.arange(4), seed=0)
    title = fig.axes[0].get_title()
    assert title == "growth tracking, MAPE 4.00 +- 2.00 % (mean over 2 seeds)"
    labels = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
    assert "greedy policy (seed 0, MAPE 2.00 %)" in labels  # the drawn seed's own MAPE
    plt.close(fig)
    fig = plots.growth_figure(result, np.arange(4), seed=0, title="tank, mdp=tracking")
    assert fig.axes[0].get_title() == "tank, mdp=tracking, MAPE 4.00 +- 2.00 % (mean over 2 seeds)"
    plt.close(fig)
