"""The yardstick baselines beside the oracle, table search and the table DP, on one task.

Usage: .venv/bin/python scripts/yardsticks.py [OVERRIDE ...]   e.g. system=tank
Runs :func:`aquajax.baselines.suite.run` on the first grid point of ``config.resolve(config.compose(OVERRIDES))``
as ``aquajax-train`` does after training, and prints MAPE %, final weight g, feed g per fish, the objective
and the seconds (compilation included) of each baseline, and the gains the feedback search chose. The
baselines are those of :data:`NAMES`, or of a ``baselines=[...]`` override
(e.g. ``baselines=[feedback] baseline_options.weigh_every=14``).
"""

import sys

import jax

from aquajax import config
from aquajax.baselines import suite

NAMES = ("oracle", "table_search", "dp", "feedback", "inverse", "inverse_continuous")


def main(overrides: list[str]) -> None:
    setup = config.resolve(config.compose(overrides))
    first = jax.tree_util.tree_map(lambda x: x[:1], config.batch(setup)[0])  # the first point's first seed
    s = setup.static
    chosen = any(o.startswith("baselines=") for o in overrides)
    options = setup.baselines if chosen else setup.baselines._replace(names=NAMES)
    results = suite.run(options, first.env, first.agent.gamma, s.env, s.grid, s.episode_end, s.max_steps)
    target = float(first.env.w_ref[0, s.env.horizon])
    print(f"overrides {overrides}: {s.env.system}, {s.env.horizon} days, target {target:.1f} g")
    print(f"  {'baseline':<26}{'MAPE %':>8}{'final g':>9}{'feed g':>9}{'objective':>11}{'s':>6}")
    for name, r in results.items():
        m = r.metrics
        print(f"  {suite.LABELS[name]:<26}{float(m['mape'][0]):>8.2f}{float(m['final_weight'][0]):>9.1f}"
              f"{float(m['total_food'][0]):>9.1f}{float(r.objective[0]):>11.3f}{r.seconds:>6.1f}")
    if "feedback" not in results:
        return
    gains = results["feedback"].extra
    print(f"  feedback gains: scale c = {float(gains['scale'][0]):.4f}, gain k = {float(gains['gain'][0]):g}")


if __name__ == "__main__":
    main(sys.argv[1:])
