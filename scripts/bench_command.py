"""A command's training speed against the fast plain-Python loop, measured in the same minute.

    .venv/bin/python scripts/bench_command.py [OVERRIDE ...]

Runs ``aquajax-train OVERRIDES baselines=[] output.figures=false`` in a temporary directory
(default overrides: ``+experiment=paper_table5 mdp=tracking train.episodes=3000``), reads the
env steps and training seconds it reports, then times :func:`aquajax.fastloop.run` (one run,
one env, the same MDP) right after, the best of three tries (the machine is shared: the
baseline gets its fastest minute), and prints one JSON line: both speeds and their ratio.
"""

from __future__ import annotations

import json
import re
import subprocess
import sys
import tempfile
import time

DEFAULT = ["+experiment=paper_table5", "mdp=tracking", "train.episodes=3000"]
PYTHON_EPISODES, PYTHON_TRIES = 150, 3
TRAINED = re.compile(r"trained (\d+) runs, ([0-9.e+]+) env steps in ([0-9.]+) s")


def main(argv: list[str]) -> None:
    overrides = argv or DEFAULT
    with tempfile.TemporaryDirectory(prefix="aquajax-bench-command-") as tmp:
        command = ["aquajax-train", *overrides, "baselines=[]", "output.figures=false", f"hydra.run.dir={tmp}/run"]
        t0 = time.perf_counter()
        out = subprocess.run([sys.executable, "-m", "aquajax.cli", *command[1:]], capture_output=True, text=True,
                             cwd=tmp)
        wall = time.perf_counter() - t0
    found = TRAINED.search(out.stdout + out.stderr)
    if out.returncode != 0 or found is None:
        raise SystemExit(f"{' '.join(command)} failed:\n{out.stderr[-2000:]}")
    runs, steps, seconds = int(found[1]), float(found[2]), float(found[3])

    from aquajax import config, fastloop

    setup = config.resolve(config.compose(overrides))
    python_rate = 0.0
    for _ in range(PYTHON_TRIES):
        t0 = time.perf_counter()
        loop = fastloop.run(setup.static._replace(n_envs=1), setup.params, episodes=PYTHON_EPISODES)
        python_rate = max(python_rate, loop.steps / (time.perf_counter() - t0))
    rate = steps / seconds
    print(json.dumps({
        "command": " ".join(command[:-1]), "runs": runs, "env_steps": steps, "train_s": seconds,
        "command_wall_s": round(wall, 1), "env_steps_per_s": round(rate),
        "python_env_steps_per_s": round(python_rate), "ratio_vs_python": round(rate / python_rate, 2),
        "ratio_vs_python_whole_command": round(steps / wall / python_rate, 2),
    }))


if __name__ == "__main__":
    main(sys.argv[1:])
