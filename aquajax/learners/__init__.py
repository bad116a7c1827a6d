"""Tabular learners, plug-ins of the batched trainer (:mod:`aquajax.train`).

Each learner is a module of this package with ``make(shape) -> Learner``
(:mod:`aquajax.learners.base` states the interface), chosen by its module name with the config
group ``learner=`` (``conf/learner/<name>.yaml``). Adding a learner is one module and one
config file: the package's modules are the registry.
"""

from __future__ import annotations

import importlib
import pkgutil

from aquajax.learners.base import AgentParams, Learner, Shape, Transition, Written, check_params

NAMES = tuple(sorted(m.name for m in pkgutil.iter_modules(__path__) if m.name != "base"))


def make(name: str, shape: Shape) -> Learner:
    """The learner ``name`` (one of :data:`NAMES`) built for ``shape``."""
    if name not in NAMES:
        raise ValueError(f"unknown learner {name!r}; allowed: {list(NAMES)}")
    return importlib.import_module(f"{__name__}.{name}").make(shape)


__all__ = ["NAMES", "AgentParams", "Learner", "Shape", "Transition", "Written", "check_params", "make"]
