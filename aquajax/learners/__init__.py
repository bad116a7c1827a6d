"""Tabular learners, plug-ins of the batched trainer (:mod:`aquajax.train`).

Each learner is a module of this package with ``make(shape, **options) -> Learner`` and
``SETTINGS``, the ``learner.*`` keys it reads (:mod:`aquajax.learners.base` states the
interface), chosen by its module name with the config group ``learner=``
(``conf/learner/<name>.yaml``, which sets those keys). Adding a learner is one module and one
config file: the package's modules are the registry.

- ``q_learning``: Watkins's one-step Q-learning, the paper's Algorithm 1 (the paper presets');
- ``q_lambda``: Watkins's Q(lambda), eligibility traces cut after an exploratory action (the
  default: ``mdp=tuned`` picks it);
- ``double_q``: double Q-learning, two tables, each updated with the other's value;
- ``expected_sarsa``: the target's next value is its expectation under the episode's
  epsilon-greedy policy;
- ``dyna_q``: Q-learning plus planning updates from a table model of the transitions seen.

:data:`DEEP` names the deep learners (rejax's agents, the ``[deeprl]`` extra): they train with
:mod:`aquajax.deeprun`, not with this package's trainer, and read :data:`DEEP_SETTINGS`.
"""

from __future__ import annotations

import importlib
import inspect
import pkgutil
from collections.abc import Iterable, Mapping
from typing import Any

from aquajax.learners.base import AgentParams, Learner, Shape, Transition, Written, check_params

NAMES = tuple(sorted(m.name for m in pkgutil.iter_modules(__path__) if m.name != "base"))
DEEP = ("dqn", "ppo", "sac")  # rejax's agents (aquajax.deeprl), conf/learner/<name>.yaml
# the learner.* keys a deep learner reads
DEEP_SETTINGS = ("rejax", "actions", "observe", "learning_rate_decay", "chunks", "cages")
# learner.actions: the table's action grid; a continuous f (and T), the agent acting in [-1, 1] per control mapped
# onto the grid's bounds, or in the controls' own units clipped to those bounds (continuous_bounds)
DEEP_ACTIONS = ("grid", "continuous", "continuous_bounds")
OBSERVATIONS = ("water", "error")  # learner.observe: the day's water; the weighed weight's relative error
# learner.learning_rate_decay: learner.rejax.learning_rate throughout, or falling linearly to 0 over the run's
# gradient steps (PPO's, whose count the run knows in advance)
LEARNING_RATE_DECAYS = ("none", "linear")


def _module(name: str):
    if name not in NAMES:
        raise ValueError(f"unknown learner {name!r}; allowed: {list(NAMES)}")
    return importlib.import_module(f"{__name__}.{name}")


def settings(name: str) -> tuple[str, ...]:
    """The ``learner.*`` keys learner ``name`` reads (its module's ``SETTINGS``): static ones are
    keyword arguments of its ``make``, the others fields of :class:`AgentParams`; a deep
    learner's are :data:`DEEP_SETTINGS`."""
    if name in DEEP:
        return DEEP_SETTINGS
    return tuple(_module(name).SETTINGS)


def make(name: str, shape: Shape, options: Mapping[str, Any] | Iterable[tuple[str, Any]] = ()) -> Learner:
    """The learner ``name`` (one of :data:`NAMES`) built for ``shape`` with its static ``options``
    (e.g. ``{"planning_steps": 5}``; its ``make``'s keyword arguments, defaults where left out)."""
    module, options = _module(name), dict(options)
    accepted = [p for p in inspect.signature(module.make).parameters if p != "shape"]
    for key in options:
        if key not in accepted:
            raise ValueError(f"learner.{key} is not a setting of learner={name}; its static settings: {accepted}")
    return module.make(shape, **options)


__all__ = ["DEEP", "DEEP_ACTIONS", "DEEP_SETTINGS", "LEARNING_RATE_DECAYS", "NAMES", "OBSERVATIONS", "AgentParams",
           "Learner", "Shape", "Transition", "Written", "check_params", "make",
           "settings"]
