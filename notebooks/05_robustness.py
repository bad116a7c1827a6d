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
# # Every policy on disturbed cages and tanks
#
# Trains the default cage learner and the Fig. 6 tank learner, then rolls every policy
# (each seed's greedy Q-table, the oracle's schedule, MPC, the DP and searched tables, the
# fine-grid DP, the farm table, the constant ration) out on many disturbed systems for
# each scenario of `conf/disturbance/`, and draws the MAPE distributions side by side.
#
# Settings from the environment: `AQUAJAX_NB_EPISODES` (default: each experiment's),
# `AQUAJAX_NB_SEEDS` (default 10), `AQUAJAX_NB_CAGES` (default 4096), `AQUAJAX_NB_MPC_CAGES`
# (default 32), `AQUAJAX_NB_SCENARIOS` (default all, comma-separated), `AQUAJAX_NB_BASELINES`
# (default all, comma-separated). CI runs it with a few episodes, cages, scenarios and baselines.

# %%
import os

import matplotlib.pyplot as plt
import numpy as np
from omegaconf import OmegaConf

from aquajax import config
from aquajax.experiment import pipeline, robustness
from aquajax.sim import disturbance

episodes = os.environ.get("AQUAJAX_NB_EPISODES")
seeds = int(os.environ.get("AQUAJAX_NB_SEEDS", "10"))
cages = int(os.environ.get("AQUAJAX_NB_CAGES", "4096"))
mpc_cages = int(os.environ.get("AQUAJAX_NB_MPC_CAGES", "32"))
scenarios = tuple(os.environ.get("AQUAJAX_NB_SCENARIOS", ",".join(disturbance.NAMES)).split(","))
baselines = os.environ.get("AQUAJAX_NB_BASELINES")  # comma-separated subset; default: all of the run's


def trained(overrides):
    overrides = overrides + [f"train.seeds={seeds}", "output.progress=false", "baselines=[]"]
    if episodes:
        overrides.append(f"train.episodes={episodes}")
    setup = config.resolve(config.compose(overrides))
    (result,), _ = pipeline.run(setup, progress=False)
    chosen = [f"baselines=[{baselines}]"] if baselines else []
    return setup._replace(baselines=config.resolve(config.compose(chosen)).baselines), result.q


def scenario(name):
    return disturbance.from_config(OmegaConf.to_container(OmegaConf.load(config.conf_dir() / "disturbance"
                                                                         / f"{name}.yaml")))


def draw(setup, q, title):
    """Median MAPE (5-95 % bars) of every policy under every scenario."""
    medians, fns = {}, robustness.policies(setup, q)
    for name in scenarios:
        outcomes, _ = robustness.evaluate_policies(setup, fns, scenario(name), cages, seed=0, mpc_cages=mpc_cages)
        for policy, o in outcomes.items():
            x = np.asarray(o.metrics["mape"], float)
            medians.setdefault(policy, []).append(np.percentile(x[np.isfinite(x)], (5, 50, 95)))
    fig, ax = plt.subplots(figsize=(12, 5))
    width = 0.8 / len(medians)
    for k, (policy, rows) in enumerate(medians.items()):
        rows = np.asarray(rows)
        x = np.arange(len(scenarios)) + k * width
        ax.errorbar(x, rows[:, 1], yerr=[rows[:, 1] - rows[:, 0], rows[:, 2] - rows[:, 1]], fmt="o", ms=3,
                    label=policy, capsize=2)
    ax.set_xticks(np.arange(len(scenarios)) + 0.4, scenarios)
    ax.set_yscale("log")
    ax.set(ylabel="MAPE % (median, 5-95 %)", title=f"{title}: {cages} disturbed systems per scenario")
    ax.legend(fontsize=6, ncol=4)
    fig.tight_layout()
    plt.show()


# %% [markdown]
# ## Floating cages (the default learner)

# %%
cage_setup, cage_q = trained([])
draw(cage_setup, cage_q, "cage")

# %% [markdown]
# ## Tanks on land (Fig. 6 experiment)

# %%
tank_setup, tank_q = trained(["+experiment=paper_fig6_tank"])
draw(tank_setup, tank_q, "tank")
