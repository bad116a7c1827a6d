"""Tabular learners, plug-ins of the batched trainer (:mod:`aquajax.training.train`).

Each learner is a module of this package with ``make(shape, **options) -> Learner``,
``SETTINGS`` (its ``learner.*`` keys: name -> :class:`Setting`, their defaults and ranges), an
optional ``LABEL`` (its console name) and ``warnings(settings, gamma)``
(:mod:`aquajax.learners.base` states the interface), chosen by its module name with the config
group ``learner=`` (``conf/learner/<name>.yaml``, which names it). Adding a learner, settings
included, is one module and one config file: the package's modules are the registry, and the
schema, the checks and the console read the rest from the module.

- ``q_learning``: Watkins's one-step Q-learning, the paper's Algorithm 1 (the paper presets');
- ``q_lambda``: Watkins's Q(lambda), eligibility traces cut after an exploratory action (the
  default: ``mdp=tuned`` picks it);
- ``double_q``: double Q-learning, two tables, each updated with the other's value;
- ``expected_sarsa``: the target's next value is its expectation under the episode's
  epsilon-greedy policy;
- ``dyna_q``: Q-learning plus planning updates from a table model of the transitions seen.

:data:`DEEP` names the deep learners (rejax's agents, the ``[deeprl]`` extra): they train with
:mod:`aquajax.experiment.deeprun`, not with this package's trainer, and read :data:`DEEP_SETTINGS`.
:data:`RETIRED` names the learners withdrawn and why (DQN and SAC: they did not learn the task).
"""

from __future__ import annotations

import importlib
import pkgutil
from collections.abc import Iterable, Mapping
from typing import Any

from aquajax.learners.base import AGENT_RULES, AgentParams, Learner, Setting, Shape, Transition, Written, check_params

# the tabular learners: every module but base (deep/ holds the rejax adapters)
NAMES = tuple(sorted(m.name for m in pkgutil.iter_modules(__path__) if m.name != "base" and not m.ispkg))
DEEP = ("ppo",)  # rejax's agents (aquajax.learners.deep.deeprl), conf/learner/<name>.yaml
DEEP_LABELS = {"ppo": "PPO"}
# learners offered before and withdrawn, with the measured reason (learner=<name> says it)
RETIRED = {
    "dqn": "rejax's DQN did not learn the cage task within a budget that fits 2 cores (docs/baselines.md)",
    "sac": "rejax's SAC did not learn the cage task within a budget that fits 2 cores (docs/baselines.md)",
}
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


def settings(name: str) -> dict[str, Setting] | tuple[str, ...]:
    """The ``learner.*`` settings learner ``name`` reads: its module's ``SETTINGS`` (name ->
    :class:`Setting`: static ones are keyword arguments of its ``make``, per-run ones the leaves of
    :attr:`AgentParams.learner`); a deep learner's, :data:`DEEP_SETTINGS` (its yaml sets them)."""
    if name in DEEP:
        return DEEP_SETTINGS
    return dict(_module(name).SETTINGS)


def declared() -> dict[str, Setting]:
    """Every tabular learner's settings by key, for the schema; a key two learners declare must
    mean the same (the same :class:`Setting`)."""
    out: dict[str, Setting] = {}
    for name in NAMES:
        for key, setting in settings(name).items():
            if key in DEEP_SETTINGS or out.setdefault(key, setting) != setting:
                raise TypeError(f"learner {name}'s setting {key!r} clashes with another learner's declaration")
    return out


def label(name: str) -> str:
    """Learner ``name``'s console name: its module's ``LABEL`` (a deep learner's :data:`DEEP_LABELS`)."""
    if name in DEEP:
        return DEEP_LABELS[name]
    return getattr(_module(name), "LABEL", name)


def warnings(name: str, values: Mapping[str, Any], gamma: float) -> list[str]:
    """Learner ``name``'s warnings about its settings ``values`` (per-run ones: their largest) at
    the largest discount ``gamma``: its module's ``warnings``, if it has one."""
    check = getattr(_module(name), "warnings", None) if name not in DEEP else None
    return [] if check is None else list(check(dict(values), gamma))


def check_options(name: str, options: Mapping[str, Any]) -> dict[str, Any]:
    """Learner ``name``'s static settings: ``options`` checked against its declaration, its
    defaults where left out; one-line ValueError naming the key otherwise."""
    own = {k: s for k, s in settings(name).items() if not s.per_run}
    for key in options:
        if key not in own:
            raise ValueError(f"learner.{key} is not a setting of learner={name}; its static settings: {list(own)}")
    out = {k: options.get(k, s.default) for k, s in own.items()}
    for key, value in out.items():
        s = own[key]
        whole = isinstance(s.default, int) and not isinstance(s.default, bool)
        if whole and not (isinstance(value, int) and not isinstance(value, bool)):
            raise ValueError(f"learner.{key}={value!r} must be a whole number")
        if s.rule is not None and not s.rule.ok(value):
            raise ValueError(f"learner.{key}={value!r} is out of range; allowed: "
                             f"{'a whole number ' if whole else ''}{s.rule.allowed}")
        if s.choices is not None and value not in s.choices:
            raise ValueError(f"learner.{key}={value!r} is unknown; allowed: {list(s.choices)}")
    return out


def make(name: str, shape: Shape, options: Mapping[str, Any] | Iterable[tuple[str, Any]] = ()) -> Learner:
    """The learner ``name`` (one of :data:`NAMES`) built for ``shape`` with its static ``options``
    (e.g. ``{"planning_steps": 5}``; its declared defaults where left out)."""
    return _module(name).make(shape, **check_options(name, dict(options)))


__all__ = ["AGENT_RULES", "DEEP", "DEEP_ACTIONS", "DEEP_SETTINGS", "LEARNING_RATE_DECAYS", "NAMES", "OBSERVATIONS",
           "RETIRED", "AgentParams", "Learner", "Setting", "Shape", "Transition", "Written", "check_options",
           "check_params", "declared", "label", "make", "settings", "warnings"]
