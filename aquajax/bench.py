"""``aquajax-bench``: trainer throughput against the plain-Python loop, in the same run.

Each case runs in its own process (so its peak memory is its own) and prints one
JSON line: system, runs, envs, env_steps_per_s of the jitted trainer (steady
state, compilation excluded), compile_s, peak_rss_mb, the Q-tables' size, and
the plain loop's env-steps/s on the same MDP with the ratio between the two.

    aquajax-bench                       # the default cases
    aquajax-bench --case cage_4096x1    # one case
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import time

CASES = {
    # name: (system, runs, envs, dw, dt, episodes per timed chunk)
    "cage_4096x1": ("cage", 4096, 1, 10.0, 7, 4),
    "cage_64x64": ("cage", 64, 64, 10.0, 7, 4),
    "tank_1024x1": ("tank", 1024, 1, 10.0, 7, 4),
}
LOOP_EPISODES = 20


def _setup(system: str, dw: float, dt: int, envs: int, chunk: int):
    from aquajax import config

    return config.resolve(config.compose([
        f"system={system}", f"discretise.dw={dw}", f"discretise.dt={dt}",
        f"train.envs_per_run={envs}", f"train.chunk={chunk}", "train.episodes=100000",
        "train.stop_patience=0",
    ]))


def run_case(name: str) -> dict:
    import jax
    import numpy as np

    from aquajax import loop, train

    system, runs, envs, dw, dt, chunk = CASES[name]
    setup = _setup(system, dw, dt, envs, chunk)
    static = setup.static._replace(record_policy_changes=False)
    init, run_chunk, _ = train.make_train(static)
    params = jax.tree_util.tree_map(lambda x: jax.numpy.broadcast_to(x, (runs,) + np.shape(x)), setup.params)
    keys = jax.random.split(jax.random.PRNGKey(0), runs)
    state = jax.jit(init)(keys, params)
    t0 = time.perf_counter()
    compiled = jax.jit(run_chunk, donate_argnums=0).lower(state, params).compile()
    compile_s = time.perf_counter() - t0
    state, _ = compiled(state, params)  # warm-up
    jax.block_until_ready(state.q)
    repeats, t0 = 2, time.perf_counter()
    for _ in range(repeats):
        state, _ = compiled(state, params)
    jax.block_until_ready(state.q)
    seconds = time.perf_counter() - t0
    steps = repeats * chunk * static.max_steps * runs * envs
    table_mb = runs * static.grid.n_states * static.env.n_actions * 4 / 2**20
    peak_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024

    single = setup.static._replace(n_envs=1, episodes=LOOP_EPISODES)
    t0 = time.perf_counter()
    result = loop.run(single, setup.params)
    loop_rate = result.steps / (time.perf_counter() - t0)
    rate = steps / seconds
    return {
        "case": name, "system": system, "runs": runs, "envs": envs, "dw": dw, "dt": dt,
        "states": static.grid.n_states, "actions": static.env.n_actions,
        "env_steps_per_s": round(rate), "compile_s": round(compile_s, 2),
        "peak_rss_mb": round(peak_mb), "q_tables_mb": round(table_mb, 1),
        "memory_budget_mb": round(2 * table_mb + 500),
        "loop_env_steps_per_s": round(loop_rate), "ratio_vs_loop": round(rate / loop_rate, 1),
        "device": jax.devices()[0].platform,
    }


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(prog="aquajax-bench", description=__doc__.splitlines()[0])
    parser.add_argument("--case", action="append", choices=sorted(CASES),
                        help="case to run (repeatable; default: all)")
    parser.add_argument("--inline", action="store_true", help="run in this process (internal)")
    args = parser.parse_args(argv)
    names = args.case or list(CASES)
    if args.inline:
        for name in names:
            print(json.dumps(run_case(name)), flush=True)
        return
    for name in names:
        proc = subprocess.run([sys.executable, "-m", "aquajax.bench", "--inline", "--case", name],
                              capture_output=True, text=True)
        if proc.returncode != 0:
            print(json.dumps({"case": name, "error": proc.stderr.strip().splitlines()[-1:]}), flush=True)
        else:
            print(proc.stdout.strip().splitlines()[-1], flush=True)


if __name__ == "__main__":
    main()
