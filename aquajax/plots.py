"""Figures of a run: growth tracking (paper Fig. 5b/6b) and policy improvement (Fig. 5a/6a)."""

from __future__ import annotations

from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from aquajax.pipeline import PointResult


def growth_figure(result: PointResult, days: np.ndarray, seed: int, title: str = "") -> plt.Figure:
    """Reference vs achieved weight (best seed, with the range over seeds), feeding and temperature."""
    r = result.rollout
    fig, axes = plt.subplots(3, 1, figsize=(7, 7.5), sharex=True,
                             gridspec_kw={"height_ratios": [3, 1.3, 1.3]})
    ax = axes[0]
    ax.plot(days, r.w_ref[seed], "k--", lw=1.5, label="reference $w^d$")
    if len(r.w) > 1:
        ax.fill_between(days, r.w.min(0), r.w.max(0), color="C0", alpha=0.2,
                        label=f"range over {len(r.w)} seeds")
    ax.plot(days, r.w[seed], "C0", lw=1.5, label=f"greedy policy (seed {seed})")
    ax.set_ylabel("weight (g)")
    ax.legend(loc="upper left")
    mape = result.metrics["mape"][seed]
    ax.set_title(title or f"growth tracking, MAPE {mape:.2f} %")
    axes[1].step(days[:-1], r.f[seed], where="post", color="C1")
    axes[1].set_ylabel("feeding level f")
    axes[1].set_ylim(0, 1.05)
    axes[2].step(days[:-1], r.T[seed], where="post", color="C3")
    axes[2].set_ylabel("temperature (C)")
    axes[2].set_xlabel("day")
    fig.tight_layout()
    return fig


def policy_figure(result: PointResult) -> plt.Figure:
    """States whose greedy action changed after each episode, per seed."""
    fig, ax = plt.subplots(figsize=(7, 3.5))
    for i, row in enumerate(result.policy_changes):
        n = int(result.episodes[i])
        ax.plot(np.arange(1, n + 1), np.maximum(row[:n], 0.5), lw=0.6, alpha=0.6)
    ax.set_yscale("log")
    ax.set_xlabel("episode")
    ax.set_ylabel("states with a new greedy action")
    ax.set_title("policy improvement (one line per seed)")
    fig.tight_layout()
    return fig


def save(fig: plt.Figure, path: Path) -> None:
    fig.savefig(path, dpi=120)
    plt.close(fig)
