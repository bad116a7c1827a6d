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
# # Sensitivity tables (paper Tables 4-6) with error bars
#
# Reads the runs that `make repro` writes to `results/<table>/<mdp>/` and plots our
# mean MAPE and training episodes over seeds (error bars: one standard deviation)
# beside the paper's single runs. Without those results (or with `AQUAJAX_NB_EPISODES`
# set, as in CI) it first trains each table into a temporary folder with that many
# episodes and `AQUAJAX_NB_SEEDS` seeds.

# %%
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from aquajax.reporting import report

mdp = os.environ.get("AQUAJAX_NB_MDP", "tracking")
episodes = os.environ.get("AQUAJAX_NB_EPISODES")
seeds = os.environ.get("AQUAJAX_NB_SEEDS", "10")
root = Path(os.environ.get("AQUAJAX_RESULTS", "../results"))
tables = ("paper_table4", "paper_table5", "paper_table6")

if episodes or not all((root / t / mdp / "latest").is_dir() for t in tables):
    root = Path(tempfile.mkdtemp(prefix="aquajax_tables_"))
    for table in tables:
        out = root / table / mdp / "latest"
        where = "hydra.sweep.dir" if table == "paper_table4" else "hydra.run.dir"
        subprocess.run(
            [sys.executable, "-m", "aquajax.commands.train", f"+experiment={table}", f"mdp={mdp}",
             f"train.episodes={episodes or 30000}", f"train.seeds={seeds}", "output.figures=false",
             "output.progress=false", "baselines=[]", f"{where}={out}"],
            check=True, capture_output=True,
        )
print("runs from", root)

# %%
def plot_table(table: str, ax_mape, ax_episodes):
    rows = report.build_rows(table, report.collect(root / table / mdp / "latest"))
    labels = ["/".join(map(str, r.key)) for r in rows]
    x = np.arange(len(rows))
    for ax, column in ((ax_mape, "mape"), (ax_episodes, "episodes")):
        ax.errorbar(x - 0.1, [r.ours[column]["mean"] for r in rows],
                    yerr=[r.ours[column]["std"] for r in rows], fmt="o", capsize=3, label="aquajax (mean +- sd)")
        ax.plot(x + 0.1, [r.paper[column] if r.paper else np.nan for r in rows], "s", label="paper (one run)")
        ax.set_xticks(x, labels, rotation=45, ha="right", fontsize=8)
        ax.set_ylabel(report.LABELS[column])
    ax_mape.set_title(f"{table} ({'/'.join(report.PAPER[table]['keys'])}), mdp={mdp}")
    ax_mape.legend(fontsize=8)


fig, axes = plt.subplots(2, 3, figsize=(16, 7))
for i, table in enumerate(tables):
    plot_table(table, axes[0, i], axes[1, i])
fig.tight_layout()
plt.show()
