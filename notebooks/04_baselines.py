# ---
# jupyter:
#   jupytext:
#     formats: py:percent
#     text_representation:
#       extension: .py
#       format_name: percent
#   kernelspec:
#     display_name: Python 3
#     language: python
#     name: python3
# ---

# %% [markdown]
# # The learner beside the baselines
#
# Trains the default cage experiment (`make run`) and the tank experiment of Fig. 6, then
# draws every seed's greedy policy beside the baselines computed on the same reference,
# system and reward: the open-loop oracle (optimal schedule by L-BFGS through the growth
# model), MPC, value iteration on the learner's own table (DP), backward induction on a
# fine weight grid (DP fine), the farm feeding table and the constant ration.
#
# Settings from the environment: `AQUAJAX_NB_EPISODES` (default: each experiment's),
# `AQUAJAX_NB_SEEDS` (default 10). CI runs it with a few episodes.

# %%
import os

import matplotlib.pyplot as plt
import numpy as np

from aquajax import config, learners
from aquajax.baselines import suite
from aquajax.experiment import pipeline

episodes = os.environ.get("AQUAJAX_NB_EPISODES")
seeds = int(os.environ.get("AQUAJAX_NB_SEEDS", "10"))


def train(overrides):
    overrides = overrides + [f"train.seeds={seeds}", "output.progress=false"]
    if episodes:
        overrides.append(f"train.episodes={episodes}")
    setup = config.resolve(config.compose(overrides))
    (result,), _ = pipeline.run(setup, progress=False)
    return setup, result


def draw(setup, result, title):
    """Weights (seeds thin, baselines bold) and MAPE per policy."""
    days = setup.reference.day
    fig, (ax, bars) = plt.subplots(1, 2, figsize=(12, 4.5), gridspec_kw={"width_ratios": [3, 2]})
    ax.plot(days, result.rollout.w_ref[0], "k--", lw=1.5, label="reference")
    for w in result.rollout.w:
        ax.plot(days, w, color="C0", lw=0.5, alpha=0.5)
    for k, (name, b) in enumerate(result.baselines.items()):
        ax.plot(days, b.rollout.w, color=f"C{k + 1}", lw=1.2, label=suite.LABELS[name])
    ax.set_ylim(0, 1.15 * float(result.rollout.w_ref[0].max()))
    learner = learners.label(setup.learner)
    ax.set(xlabel="day", ylabel="weight (g)", title=f"{title}: {learner} seeds (thin) and baselines")
    ax.legend(fontsize=7)
    names = [learner] + [suite.LABELS[n] for n in result.baselines]
    values = [float(np.mean(result.metrics["mape"]))] + [b.metrics["mape"] for b in result.baselines.values()]
    bars.barh(names, values, color=["C0"] + [f"C{k + 1}" for k in range(len(result.baselines))])
    bars.errorbar(values[0], 0, xerr=float(np.std(result.metrics["mape"])), color="k", capsize=3)
    bars.set_xscale("log")
    bars.set(xlabel=f"MAPE % (log scale; {learner}: mean +- std over seeds)")
    fig.tight_layout()
    plt.show()


# %% [markdown]
# ## Floating cages (the default `make run`)

# %%
cage_setup, cage = train([])
draw(cage_setup, cage, "cage")

# %% [markdown]
# ## Tanks on land (Fig. 6 experiment)

# %%
tank_setup, tank = train(["+experiment=paper_fig6_tank"])
draw(tank_setup, tank, "tank")
