"""Train a rejax agent on an aquajax task for several seeds and judge its deterministic policy.

    .venv/bin/python scripts/deeprl_measure.py --agent ppo --seeds 10 --steps 3000000 [--continuous]
        [--water] [--set rejax_key=value ...] [-- aquajax-train overrides]

Prints the MAPE (mean +- std over the seeds, and the worst), the feed, the environment steps and
the wall time (training compiled and run in one jitted vmap over the seeds). Needs the extra:
pip install -e '.[deeprl]'.
"""

from __future__ import annotations

import argparse
import ast
import time

import jax
import numpy as np

from aquajax import config, deeprl, metrics

# rejax's settings for every agent here (its own defaults otherwise): per-step rewards span
# about -2.4e3 to -0.01, so the on-policy agents normalise them; gamma 1 failed in a first try.
COMMON = {"gamma": 0.99, "skip_initial_evaluation": True}
ON_POLICY = {"normalize_rewards": True}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--agent", choices=deeprl.AGENTS, default="ppo")
    parser.add_argument("--seeds", type=int, default=2)
    parser.add_argument("--steps", type=int, default=1_000_000, help="environment steps per seed")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--continuous", action="store_true", help="a continuous feeding level (and temperature)")
    parser.add_argument("--water", action="store_true", help="the day's water in the observation")
    parser.add_argument("--set", nargs="*", default=[], help="rejax settings, key=value (Python literals)")
    parser.add_argument("overrides", nargs="*", help="aquajax-train overrides (after --)")
    args = parser.parse_args()
    settings = dict(COMMON, total_timesteps=args.steps, eval_freq=args.steps)
    if args.agent == "ppo":
        settings.update(ON_POLICY)
    for item in args.set:
        key, _, value = item.partition("=")
        settings[key] = ast.literal_eval(value)
    setup = config.resolve(config.compose(args.overrides))
    fish = deeprl.Fish(setup.static.env, setup.params.env, deeprl.Observation(water=args.water), args.continuous)
    agent = deeprl.agent(args.agent, fish, settings)
    t0 = time.perf_counter()
    states = jax.block_until_ready(deeprl.train(agent, args.seeds, args.seed))
    seconds = time.perf_counter() - t0
    rollouts = deeprl.rollouts(agent, states, fish, setup.params.env)
    scores = {k: np.asarray(v) for k, v in metrics.summary(rollouts.w, rollouts.w_ref, rollouts.ration).items()}
    mape = scores["mape"]
    print(f"{args.agent} ({'continuous' if args.continuous else 'grid'} action{', water' if args.water else ''}) "
          f"{' '.join(args.overrides)}: MAPE {mape.mean():.2f} +- {mape.std():.2f} % over {args.seeds} seeds, "
          f"worst {mape.max():.2f} %, median {np.median(mape):.2f} %; feed {scores['total_food'].mean():.1f} g; "
          f"{args.steps * args.seeds:.3g} env steps in {seconds:.0f} s (compilation included)")
    print("per seed MAPE:", " ".join(f"{x:.2f}" for x in mape))


if __name__ == "__main__":
    main()
