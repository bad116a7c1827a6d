"""A command's training speed against the fast plain-Python loop and the C loop, measured in the same minute.

    .venv/bin/python scripts/bench_command.py [OVERRIDE ...]

Runs ``aquajax-train OVERRIDES baselines=[] output.figures=false`` in a temporary directory
(default overrides: ``+experiment=paper_table5 mdp=tracking train.episodes=3000``), reads the
env steps and training seconds it reports, then times :func:`benchmarks.fastloop.run` (one run,
one env, the same MDP) right after, the best of three tries (the machine is shared: the
baseline gets its fastest minute), then the C loop (``benchmarks/loop.c``, compiled as
``aquajax-bench`` compiles it: one run, one env, the same MDP, the stopping rule off so that it
trains all its episodes; again the best of three tries), and prints one JSON line: the speeds and
the ratios, training alone and the whole command (start, imports, compilation, evaluation and
outputs included). Without a C compiler the C fields are null and ``c_loop`` says why.
"""

from __future__ import annotations

import json
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

DEFAULT = ["+experiment=paper_table5", "mdp=tracking", "train.episodes=3000"]
PYTHON_EPISODES, PYTHON_TRIES = 150, 3
C_TRIES = 3  # the C loop's episodes are aquajax-bench's (bench.C_EPISODES) for the system
TRAINED = re.compile(r"trained (\d+) runs, ([0-9.e+]+) env steps in ([0-9.]+) s")


def main(argv: list[str]) -> None:
    overrides = argv or DEFAULT
    with tempfile.TemporaryDirectory(prefix="aquajax-bench-command-") as tmp:
        command = ["aquajax-train", *overrides, "baselines=[]", "output.figures=false", f"hydra.run.dir={tmp}/run"]
        t0 = time.perf_counter()
        out = subprocess.run([sys.executable, "-m", "aquajax.commands.train", *command[1:]], capture_output=True,
                             text=True, cwd=tmp)
        wall = time.perf_counter() - t0
    found = TRAINED.search(out.stdout + out.stderr)
    if out.returncode != 0 or found is None:
        raise SystemExit(f"{' '.join(command)} failed:\n{out.stderr[-2000:]}")
    runs, steps, seconds = int(found[1]), float(found[2]), float(found[3])

    from aquajax import config

    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # the checkout, for benchmarks/
    from benchmarks import fastloop

    setup = config.resolve(config.compose(overrides))
    python_rate = 0.0
    for _ in range(PYTHON_TRIES):
        t0 = time.perf_counter()
        loop = fastloop.run(setup.static._replace(n_envs=1), setup.params, episodes=PYTHON_EPISODES)
        python_rate = max(python_rate, loop.steps / (time.perf_counter() - t0))
    from aquajax.commands import bench

    single = setup.static._replace(n_envs=1)
    c_episodes = bench.C_EPISODES[single.env.system]
    c_rate = None
    with tempfile.TemporaryDirectory(prefix="aquajax-bench-command-c-") as tmp:
        c_binary, c_note = bench.compile_c(tmp)
        if c_binary is not None:
            problem = {**fastloop.problem(single, setup.params, c_episodes), "stop_patience": 0.0}
            c_rate = max(bench.run_c(c_binary, problem)["steps_per_s"] for _ in range(C_TRIES))
    rate = steps / seconds
    ratio = lambda x: None if c_rate is None else round(x / c_rate, 3)  # noqa: E731
    print(json.dumps({
        "command": " ".join(command[:-1]), "runs": runs, "env_steps": steps, "train_s": seconds,
        "command_wall_s": round(wall, 1), "env_steps_per_s": round(rate),
        "python_env_steps_per_s": round(python_rate), "ratio_vs_python": round(rate / python_rate, 2),
        "ratio_vs_python_whole_command": round(steps / wall / python_rate, 2),
        "c_loop": c_note, "c_loop_episodes": c_episodes,
        "c_env_steps_per_s": None if c_rate is None else round(c_rate),
        "ratio_vs_c": ratio(rate), "ratio_vs_c_whole_command": ratio(steps / wall),
    }))


if __name__ == "__main__":
    main(sys.argv[1:])
