"""Tabular learners, plug-ins of the batched trainer (:mod:`aquajax.train`).

Each is a module with ``make(shape) -> Learner`` (:mod:`aquajax.learners.base` states the
interface), registered here under the name the config group ``learner=`` chooses
(``conf/learner/<name>.yaml``). Adding a learner is one module and one config file.
"""

from __future__ import annotations

from aquajax.learners import q_learning
from aquajax.learners.base import AgentParams, Learner, Shape, Transition, Written, check_params

REGISTRY = {"q_learning": q_learning.make}
NAMES = tuple(REGISTRY)


def make(name: str, shape: Shape) -> Learner:
    """The learner ``name`` (one of :data:`NAMES`) built for ``shape``."""
    if name not in REGISTRY:
        raise ValueError(f"unknown learner {name!r}; allowed: {list(NAMES)}")
    return REGISTRY[name](shape)


__all__ = ["NAMES", "REGISTRY", "AgentParams", "Learner", "Shape", "Transition", "Written", "check_params", "make"]
