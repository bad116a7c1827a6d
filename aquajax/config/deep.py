"""The deep learners' ``learner.*`` settings checked against rejax's agents (the [deeprl] extra).

rejax is imported only when a deep learner is asked for, so the core package works without it.
"""

from __future__ import annotations

import dataclasses

OWNED = ("env", "env_params", "eval_callback", "eval_freq", "skip_initial_evaluation", "actor", "critic")


def import_rejax():
    """rejax, or a one-line ValueError naming the extra that installs it."""
    try:
        import rejax
    except ImportError:
        raise ValueError("deep RL learners need rejax: pip install -e '.[deeprl]'") from None
    return rejax


def check(name: str, deep: dict) -> None:
    """One-line ValueError where ``learner.*`` settings of deep learner ``name`` are unusable:
    rejax's keywords must be its agent's (``OWNED`` ones are aquajax's)."""
    rejax = import_rejax()
    cls = rejax.get_algo(name)
    fields = {f.name for f in dataclasses.fields(cls)}
    allowed = sorted((fields - set(OWNED) - {"agent"}) | {"agent_kwargs"})
    for key in deep["rejax"]:
        if key not in allowed:
            raise ValueError(f"learner.rejax.{key} is not a setting of rejax's {cls.__name__} or is aquajax's own; "
                             f"allowed: {allowed}")
    for key in ("total_timesteps", "num_envs", "num_steps", "num_minibatches", "num_epochs"):
        value = deep["rejax"].get(key)
        if key == "total_timesteps" and value is None:
            raise ValueError(f"learner.rejax.total_timesteps must be set for learner={name}")
        if value is not None and not (isinstance(value, int) and not isinstance(value, bool) and value >= 1):
            raise ValueError(f"learner.rejax.{key}={value!r} is out of range; allowed: a whole number >= 1")
