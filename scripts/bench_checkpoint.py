"""Checkpoint formats compared: aquajax's npz + json against orbax-checkpoint, same state.

Usage: .venv/bin/python scripts/bench_checkpoint.py   (orbax-checkpoint comes with the dev extras)
Prints the best of 5 saves and one load for a cage training state of 10 and of 1024 runs.
"""

import shutil
import tempfile
import time
from pathlib import Path

import jax.numpy as jnp
import numpy as np
import orbax.checkpoint as ocp

from aquajax.training import checkpoint

STATES, ACTIONS, EPISODES = 2208, 11, 15000  # the default cage table, 15000 episodes of log


def state(runs: int) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(0)
    return {"state.q": rng.random(STATES * ACTIONS * runs, dtype=np.float32),
            "state.policy": np.zeros((STATES, runs), np.int32), "state.episode": np.zeros(runs, np.int32),
            "state.key": np.zeros((runs, 2), np.uint32), "policy_changes": np.zeros((runs, EPISODES), np.int32)}


def best(fn, n=5) -> float:
    times = []
    for i in range(n):
        t0 = time.perf_counter()
        fn(i)
        times.append(time.perf_counter() - t0)
    return min(times)


def main() -> None:
    for runs in (10, 1024):
        leaves, where = state(runs), Path(tempfile.mkdtemp())
        save = best(lambda i, where=where, leaves=leaves: checkpoint.save(where / "c.npz", leaves,
                                                                          {"fingerprint": "bench"}))
        t0 = time.perf_counter()
        checkpoint.load(where / "c.npz")
        load = time.perf_counter() - t0
        ck, tree = ocp.StandardCheckpointer(), {k: jnp.asarray(v) for k, v in leaves.items()}

        def orbax_save(i, ck=ck, where=where, tree=tree):
            ck.save(where / f"orbax{i}", tree)
            ck.wait_until_finished()

        o_save = best(orbax_save)
        t0 = time.perf_counter()
        ck.restore(where / "orbax0", tree)
        o_load = time.perf_counter() - t0
        size = (where / "c.npz").stat().st_size / 1e6
        print(f"{runs:5d} runs ({size:.0f} MB): npz save {1e3 * save:.0f} ms, load {1e3 * load:.0f} ms; "
              f"orbax save {1e3 * o_save:.0f} ms, restore {1e3 * o_load:.0f} ms")
        shutil.rmtree(where)


if __name__ == "__main__":
    main()
