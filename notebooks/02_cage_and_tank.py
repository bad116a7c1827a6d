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
# # Cage and tank figures (paper Fig. 5 and 6)
#
# Trains the cage (15000 episodes) and tank (30000 episodes) experiments with 10 seeds
# under an MDP preset, then plots reference vs achieved growth, the feeding and
# temperature profiles, and the policy improvement over episodes.
#
# Settings from the environment: `AQUAJAX_NB_EPISODES` (episodes; default the paper's),
# `AQUAJAX_NB_SEEDS` (default 10), `AQUAJAX_NB_MDP` (default `tracking`). CI runs it with
# a few episodes; the full setting takes a few minutes on a 2-core CPU.

# %%
import os

import matplotlib.pyplot as plt

from aquajax import config
from aquajax.experiment import pipeline
from aquajax.reporting import io, plots

episodes = os.environ.get("AQUAJAX_NB_EPISODES")
seeds = int(os.environ.get("AQUAJAX_NB_SEEDS", "10"))
mdp = os.environ.get("AQUAJAX_NB_MDP", "tracking")


def train_and_plot(system: str):
    """Train the paper's figure experiment for ``system`` and draw its two figures."""
    overrides = [f"+experiment=paper_fig{5 if system == 'cage' else 6}_{system}", f"mdp={mdp}",
                 f"train.seeds={seeds}", "output.progress=false", "baselines=[]"]  # baselines: notebook 04
    if episodes:
        overrides.append(f"train.episodes={episodes}")
    setup = config.resolve(config.compose(overrides))
    (result,), info = pipeline.run(setup, progress=False)
    print(f"{info.runs} runs, {info.env_steps:.3g} env steps in {info.seconds:.1f} s")
    print({k: round(float(v.mean()), 2) for k, v in result.metrics.items()})
    plots.growth_figure(result, setup.reference.day, io.best_seed(result), title=f"{system}, mdp={mdp}")
    plots.policy_figure(result)
    plt.show()
    return result


# %% [markdown]
# ## Floating cages (Fig. 5)

# %%
cage = train_and_plot("cage")

# %% [markdown]
# ## Tanks on land (Fig. 6)

# %%
tank = train_and_plot("tank")
