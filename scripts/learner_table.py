"""Every learner on the default cage task and the Fig. 6 tank task, beside the yardsticks.

    .venv/bin/python scripts/learner_table.py [--tasks cage tank] [--learners q_learning dyna_q ...]
                                              [--seeds 10] [OVERRIDE ...]

For each task, trains every learner (``learner=<name>``, all seeds in one call, in this process)
and prints one markdown table: MAPE mean +- std, median and worst seed, total feed, episodes,
training wall time (compilation included), and the gap to the best table (``table_search``):
the learner's mean MAPE over the best table's. The yardsticks (oracle, table search, table DP,
inverse, feedback) are solved once per task and printed below it. Extra overrides (e.g.
``train.episodes=5000``) apply to every run; a learner given as ``NAME:KEY=VALUE,KEY=VALUE`` adds
its own (e.g. ``q_learning:agent.q_init_from=dp,agent.eps0=0.05``, a warm start). The deep
learner (``ppo``: the ``[deeprl]`` extra) is named as the tabular ones are,
e.g. ``ppo:learner.actions=grid``; its episodes are its env steps over the culture period.
Without ``--learners``, the tabular learners.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

TASKS = {"cage": [], "tank": ["+experiment=paper_fig6_tank", "mdp=tracking"]}  # the tank task: lambda 0.1
YARDSTICKS = ("oracle", "table_search", "dp", "inverse", "feedback")


def _run(overrides: list[str]):
    from aquajax import config
    from aquajax.experiment import pipeline

    setup = config.resolve(config.compose(overrides))
    t0 = time.perf_counter()
    if setup.deep is not None:  # ppo: rejax's agent (the [deeprl] extra)
        from aquajax.experiment import deeprun

        (result,), info, _ = deeprun.run(setup, progress=False)
    else:
        (result,), info = pipeline.run(setup, progress=False)
    return result, info, time.perf_counter() - t0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tasks", nargs="+", default=list(TASKS), choices=list(TASKS))
    parser.add_argument("--learners", nargs="+", default=None)
    parser.add_argument("--seeds", type=int, default=10)
    parser.add_argument("overrides", nargs="*")
    args = parser.parse_args()
    from aquajax import learners
    from aquajax.baselines import suite

    names = args.learners or list(learners.NAMES)
    for task in args.tasks:
        base = TASKS[task] + [f"train.seeds={args.seeds}", *args.overrides]
        present = [y for y in YARDSTICKS if y in suite.NAMES]
        yard, _, _ = _run(base + [f"baselines=[{','.join(present)}]", "train.episodes=1", "train.seeds=1"])
        best = yard.baselines["table_search"].metrics["mape"]
        print(f"\n### {task}: {' '.join(TASKS[task]) or 'the default run'} ({args.seeds} seeds)\n")
        print("| learner | MAPE % mean +- std | median | worst seed | feed g | episodes | train s | x best table |")
        print("|---|---|---|---|---|---|---|---|")
        for entry in names:
            name, _, own = entry.partition(":")
            result, info, _ = _run(base + [f"learner={name}", "baselines=[]", *filter(None, own.split(","))])
            m = result.metrics
            print(f"| {entry} | {np.mean(m['mape']):.2f} +- {np.std(m['mape']):.2f} | {np.median(m['mape']):.2f} | "
                  f"{np.max(m['mape']):.2f} | {np.mean(m['total_food']):.1f} | {np.mean(result.episodes):.0f} | "
                  f"{info.seconds:.0f} | {np.mean(m['mape']) / best:.2f} |", flush=True)
        print("\n| yardstick | MAPE % | feed g |\n|---|---|---|")
        for name, b in yard.baselines.items():
            print(f"| {suite.LABELS[name]} | {b.metrics['mape']:.2f} | {b.metrics['total_food']:.1f} |")


if __name__ == "__main__":
    main()
