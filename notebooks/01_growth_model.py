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
# # The growth model
#
# The bioenergetic model of Nile tilapia (paper eq. 1-3): the temperature, oxygen and
# ammonia factors over their ranges, and growth under constant feeding against the
# Thailand reference trajectory. Runs in seconds; nothing to configure.

# %%
import matplotlib.pyplot as plt
import numpy as np

from aquajax.sim import growth, reference

thailand, paper = growth.preset("thailand"), growth.preset("paper")
ref = reference.thailand()

# %% [markdown]
# ## Factors tau(T), sigma(DO), v(UIA) and k(T)

# %%
fig, axes = plt.subplots(1, 4, figsize=(15, 3.2))
T = np.linspace(22, 41, 400)
for name, p in (("thailand", thailand), ("paper", paper)):
    axes[0].plot(T, growth.tau(T, p), label=f"{name} (Topt {p.Topt})")
    axes[3].plot(T, growth.k(T, p), label=name)
axes[0].axvspan(29.6, 30.7, color="grey", alpha=0.2, label="tank actions")
axes[0].set(xlabel="T (C)", ylabel="tau", title="temperature factor")
axes[0].legend(fontsize=8)
DO = np.linspace(0, 2, 400)
axes[1].plot(DO, growth.sigma(DO, thailand))
axes[1].set(xlabel="DO (mg/l)", ylabel="sigma", title="oxygen factor (DOmin 0.3, DOcrit 1)")
UIA = np.linspace(0, 1.6, 400)
axes[2].plot(UIA, growth.v(UIA, thailand))
axes[2].set(xlabel="UIA (mg/l)", ylabel="v", title="ammonia factor")
axes[3].set(xlabel="T (C)", ylabel="k (g^(1-n)/day)", title="fasting catabolism")
axes[3].legend(fontsize=8)
fig.tight_layout()

# %% [markdown]
# ## Growth under constant feeding (cage at 29.7 C, daily Euler step)

# %%
def trajectory(f: float, days: int = ref.n_steps) -> np.ndarray:
    w = [ref.w0]
    for _ in range(days):
        w.append(float(growth.integrate(w[-1], f, 29.7, 5.0, 0.0, thailand)))
    return np.array(w)


fig, ax = plt.subplots(figsize=(7, 4))
ax.plot(ref.day, ref.weight, "k--", label="Thailand reference")
for f in (0.1, 0.15, 0.2, 0.25):
    ax.plot(ref.day, trajectory(f), label=f"f = {f}")
ax.set(xlabel="day", ylabel="weight (g)", ylim=(0, 800), title="constant feeding levels")
ax.legend()
fig.tight_layout()

# %% [markdown]
# A constant feeding level near f = 0.2 (0.6 % of body weight per day) follows the
# reference; the paper's feeding grid on [0.01, 1] reaches far beyond what tracking needs.
