"""The table DP's MAPE against ``baseline_options.dp_weights_per_bin`` on one task.

    .venv/bin/python scripts/dp_convergence.py [OVERRIDE ...]     # default: the default cage task

Prints one line per number of representative weights per bin (4, 16, 64, 256): the DP table's
greedy MAPE, its objective and the seconds it took, compilation included.
"""

import sys
import time

import jax

from aquajax import config
from aquajax.baselines import suite


def main(overrides: list[str]) -> None:
    setup = config.resolve(config.compose(overrides))
    first = jax.tree_util.tree_map(lambda x: jax.numpy.asarray(x)[None], setup.params)
    s = setup.static
    for k in (4, 16, 64, 256):
        options = setup.baselines._replace(names=("dp",), dp_weights_per_bin=k)
        t0 = time.perf_counter()
        dp = suite.run(options, first.env, first.agent.gamma, s.env, s.grid, s.episode_end, s.max_steps)["dp"]
        print(f"dp_weights_per_bin={k}: MAPE {float(dp.metrics['mape'][0]):.2f} %, "
              f"objective {float(dp.objective[0]):.3f}, {time.perf_counter() - t0:.1f} s", flush=True)


if __name__ == "__main__":
    main(sys.argv[1:])
