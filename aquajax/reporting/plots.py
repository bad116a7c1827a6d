"""Figures of a run: growth tracking (paper Fig. 5b/6b) and policy improvement (Fig. 5a/6a)."""

from __future__ import annotations

from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.ticker import LogLocator, NullFormatter, ScalarFormatter

from aquajax.baselines.suite import LABELS as BASELINE_LABELS
from aquajax.experiment.pipeline import PointResult
from aquajax.experiment.robustness import Outcome


def mape_summary(result: PointResult) -> str:
    """The MAPE as the console gives it: the mean (+- std) over the seeds."""
    mape = np.asarray(result.metrics["mape"], float)
    if len(mape) == 1:
        return f"MAPE {mape[0]:.2f} %"
    return f"MAPE {np.mean(mape):.2f} +- {np.std(mape):.2f} % (mean over {len(mape)} seeds)"


def growth_figure(result: PointResult, days: np.ndarray, seed: int, title: str = "") -> plt.Figure:
    """Reference vs achieved weight (best seed, with the range over seeds), feeding and temperature.

    The title gives the mean MAPE over the seeds, as the console does (after ``title``, if given);
    the drawn seed's own MAPE is in its legend entry.
    """
    r = result.rollout
    mape = np.asarray(result.metrics["mape"], float)
    fig, axes = plt.subplots(3, 1, figsize=(7, 7.5), sharex=True,
                             gridspec_kw={"height_ratios": [3, 1.3, 1.3]})
    ax = axes[0]
    ax.plot(days, r.w_ref[seed], "k--", lw=1.5, label="reference $w^d$")
    if len(r.w) > 1:
        ax.fill_between(days, r.w.min(0), r.w.max(0), color="C0", alpha=0.2,
                        label=f"range over {len(r.w)} seeds")
    ax.plot(days, r.w[seed], "C0", lw=1.5, label=f"greedy policy (seed {seed}, MAPE {mape[seed]:.2f} %)")
    for k, (name, b) in enumerate(result.baselines.items()):
        # tab20 past its two blues (the learner's), and a dash pattern each: ten baselines told apart
        style = dict(lw=1.0, alpha=0.8, color=plt.cm.tab20((k + 2) % 20), ls=("-", "-.", ":", (0, (5, 1)))[k % 4])
        ax.plot(days, b.rollout.w, **style, label=BASELINE_LABELS[name])
        axes[1].plot(days[:-1], b.rollout.f, **style)
        if b.rollout.T.std() > 0:
            axes[2].plot(days[:-1], b.rollout.T, **style)
    ax.set_ylabel("weight (g)")
    top = max(float(np.max(r.w_ref[seed])), float(np.max(r.w))) * 1.15
    ax.set_ylim(0, top)  # a baseline that outgrows the reference (e.g. farm table) is cut at the top
    ax.legend(loc="upper left", fontsize=7, ncols=2)
    ax.set_title(f"{title or 'growth tracking'}, {mape_summary(result)}", fontsize=10)
    axes[1].step(days[:-1], r.f[seed], where="post", color="C0")
    axes[1].set_ylabel("feeding level f")
    axes[1].set_ylim(0, 1.05)
    axes[2].step(days[:-1], r.T[seed], where="post", color="C0")
    axes[2].set_ylabel("temperature (C)")
    axes[2].set_xlabel("day")
    fig.tight_layout()
    return fig


def _rolling_mean(x: np.ndarray, window: int) -> np.ndarray:
    """Trailing mean over ``window`` episodes (shorter at the start)."""
    c = np.cumsum(np.concatenate([[0.0], x]))
    n = np.arange(1, len(x) + 1)
    lo = np.maximum(n - window, 0)
    return (c[n] - c[lo]) / (n - lo)


def policy_figure(result: PointResult) -> plt.Figure:
    """States (or plan days) whose greedy action changed after each episode: a trailing mean
    per seed (thin) and the mean over seeds (bold)."""
    fig, ax = plt.subplots(figsize=(7, 3.5))
    n_max = int(result.episodes.max())
    window = max(1, n_max // 150)
    curves = np.full((len(result.episodes), n_max), np.nan)
    # A trailing mean over `window` episodes barely moves within window / 10 of them: draw every
    # such episode (and the last), not all 30000.
    shown = np.unique(np.append(np.arange(0, n_max, max(1, window // 10)), n_max - 1))
    for i, row in enumerate(result.policy_changes):
        n = int(result.episodes[i])
        curves[i, :n] = _rolling_mean(row[:n].astype(float), window)
        mine = np.append(shown[shown < n - 1], n - 1)
        ax.plot(mine + 1, curves[i, mine], lw=0.5, alpha=0.4)
    ax.plot(shown + 1, np.nanmean(curves[:, shown], axis=0), "k", lw=1.5, label="mean over seeds")
    ax.set_yscale("symlog", linthresh=1.0)
    top = max(float(np.nanmax(curves)) if np.isfinite(curves).any() else 1.0, 1.0)
    ticks = [t for t in (0, 1, 2, 5, 10, 20, 50, 100, 200, 500, 1000, 2000, 5000) if t <= top * 1.5]
    ax.set_yticks(ticks, [str(t) for t in ticks])  # readable labels on the symlog axis
    ax.set_ylim(0, top * 1.5)
    ax.set_xlabel("episode")
    ax.set_ylabel("greedy actions changed")
    ax.set_title(f"policy improvement (trailing mean over {window} episodes)")
    ax.legend()
    fig.tight_layout()
    return fig


def save(fig: plt.Figure, path: Path) -> None:
    fig.savefig(path, dpi=120)
    plt.close(fig)


def robustness_figure(outcomes: dict[str, Outcome], scenario: str, target: float | None = None,
                      systems: str = "disturbed systems") -> plt.Figure:
    """MAPE and final weight distributions of every policy, side by side (box plots, log scales;
    the target final weight as a dashed line)."""
    names = list(outcomes)
    fig, axes = plt.subplots(1, 2, figsize=(12, 0.35 * len(names) + 2))
    for ax, metric, label in ((axes[0], "mape", "MAPE % (log scale)"),
                              (axes[1], "final_weight", "final weight g (log scale)")):
        data = [np.asarray(outcomes[n].metrics[metric], float) for n in names]
        ax.boxplot([d[np.isfinite(d)] for d in data], orientation="horizontal", whis=(5, 95), showfliers=False)
        ax.set_yticks(range(1, len(names) + 1), names)
        ax.set_xlabel(label)
        ax.set_xscale("log")
        ax.xaxis.set_major_locator(LogLocator(subs=(1.0, 2.0, 3.0, 5.0)))  # 1, 2, 3, 5 per decade: labels that fit
        ax.xaxis.set_major_formatter(ScalarFormatter())
        ax.xaxis.set_minor_formatter(NullFormatter())
        if metric == "final_weight" and target is not None:
            ax.axvline(target, color="k", ls="--", lw=1, label=f"target {target:.0f} g")
            ax.legend(loc="lower right", fontsize="small")
    fig.suptitle(f"every policy on {systems}: disturbance={scenario} (boxes 25-75 %, whiskers 5-95 %)")
    fig.tight_layout()
    return fig
