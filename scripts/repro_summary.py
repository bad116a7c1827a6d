"""Collect the reports of `scripts/repro.sh` into results/REPORT.md.

Usage: python scripts/repro_summary.py RESULTS_DIR MDP [MDP ...]
"""

import json
import sys
from pathlib import Path

FIGURES = ("paper_fig5_cage", "paper_fig6_tank")
TABLES = ("paper_table4", "paper_table5", "paper_table6")


def latest(root: Path, name: str, mdp: str) -> Path:
    """The newest invocation's directory of an experiment (results/<name>/<mdp>/latest)."""
    return root / name / mdp / "latest"


def figure_line(root: Path, name: str, mdp: str) -> str:
    path = latest(root, name, mdp) / "metrics.json"
    if not path.is_file():
        return f"| {name} | {mdp} | (missing) |"
    m = json.loads(path.read_text())
    cells = [f"{m[k]['mean']:.2f} +- {m[k]['std']:.2f}" for k in
             ("mape", "mae", "rmse", "total_food", "final_weight", "fcr", "episodes")]
    return f"| {name} | {mdp} | " + " | ".join(cells) + f" | [growth]({name}/{mdp}/latest/growth.png) |"


def main() -> None:
    root, mdps = Path(sys.argv[1]), sys.argv[2:]
    out = ["# aquajax reproduction of Chahid et al. (2021)", ""]
    out += ["## Figures 5 (cage) and 6 (tank): greedy evaluation, mean +- std over seeds", "",
            "| experiment | mdp | MAPE % | MAE g | RMSE g | food g | final g | FCR | episodes | figure |",
            "|---|---|---|---|---|---|---|---|---|---|"]
    out += [figure_line(root, name, mdp) for name in FIGURES for mdp in mdps]
    for table in TABLES:
        for mdp in mdps:
            report = latest(root, table, mdp) / "report.md"
            out += ["", f"## {table}, mdp={mdp}", ""]
            if report.is_file():
                body = report.read_text().splitlines()[1:]  # drop its own title
                out += body
            else:
                out.append("(missing)")
    (root / "REPORT.md").write_text("\n".join(out) + "\n")


if __name__ == "__main__":
    main()
