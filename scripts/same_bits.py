"""Do two versions of aquajax train the same tables? Bit for bit, on small batches of every path.

    PYTHONPATH=OLD_CHECKOUT python scripts/same_bits.py train old.npz   # tables of that version
    python scripts/same_bits.py train new.npz                           # tables of this one
    python scripts/same_bits.py compare old.npz new.npz                 # identical or not, per array

The cases cover a cage and a tank (one env per run), several envs per run, the authors' code
(``last_bins`` episodes, 7-day steps), the plan stopping rule, and ``aquajax-bench``'s setting
(``mdp=literal learner=q_learning``, cage and tank). Run with
``AQUAJAX_WORKERS=1 AQUAJAX_HOST_DEVICES=1`` so both versions train in one process on one device
(versions before 2026-12-24 read the second, later ones the first).
"""

from __future__ import annotations

import sys

import numpy as np

CASES = {
    "cage": ["train.seeds=3", "train.episodes=300", "train.chunk=100"],
    "tank": ["system=tank", "train.seeds=3", "train.episodes=200", "train.chunk=100"],
    "cage_envs": ["train.seeds=2", "train.envs_per_run=4", "train.episodes=100", "train.chunk=50"],
    "authors": ["mdp=authors_code", "train.seeds=2", "train.episodes=200", "train.chunk=100"],
    "plan": ["mdp=tracking", "train.stop_on=plan", "train.stop_patience=5", "train.seeds=2", "train.episodes=200",
             "train.chunk=50"],
    "literal_q": ["mdp=literal", "learner=q_learning", "train.seeds=3", "train.episodes=300", "train.chunk=100"],
    "literal_q_tank": ["system=tank", "mdp=literal", "learner=q_learning", "train.seeds=3", "train.episodes=200",
                       "train.chunk=100"],
}


def train(out: str) -> None:
    from aquajax import config
    try:
        from aquajax.training.runner import fit
    except ImportError:  # versions before the runner module
        from aquajax.training.train import fit
    arrays = {}
    for name, overrides in CASES.items():
        setup = config.resolve(config.compose([*overrides, "baselines=[]"]))
        params, keys, _ = config.batch(setup)
        result = fit(setup.static, params, keys, progress=False)
        state = result.state
        arrays[f"{name}_q"] = np.asarray(state.learner.q if hasattr(state, "learner") else state.q)
        arrays[f"{name}_episodes"] = np.asarray(state.episode)
        arrays[f"{name}_policy_changes"] = result.policy_changes
    np.savez(out, **arrays)


def compare(a_path: str, b_path: str) -> None:
    a, b = np.load(a_path), np.load(b_path)
    differ = [k for k in a.files if a[k].shape != b[k].shape or not np.array_equal(a[k], b[k])]
    for k in a.files:
        print(f"{k} {a[k].shape}: {'DIFFERENT' if k in differ else 'bit-identical'}")
    sys.exit(1 if differ else 0)


if __name__ == "__main__":
    {"train": train, "compare": compare}[sys.argv[1]](*sys.argv[2:])
