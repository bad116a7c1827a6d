"""Versioned benchmark tasks (``conf/task/<name>.yaml``): what a leaderboard cell trains and judges.

A task is data: a ``version``, a ``description``, the ``train`` overrides every policy's run
trains with (as ``aquajax-train`` takes them), and a ``judge``: ``kind: cages`` (every policy
rolled out on ``cages`` systems drawn from ``disturbance``, with ``scenario`` values, from
``seed``; ``disturbance: none, cages: 1`` is the nominal system) or ``kind: farms`` (simulated
farms, :class:`aquajax.farm.seasons.Options`' fields: ``farms``, ``every``, ``n_weighed``, ``cv``,
``seed``, ``truth``; the scenario ``disturbance``). :func:`content_hash` is the hash of
everything but the version; ``tests/test_tasks.py`` holds each task's hash against its version,
so a task cannot change without a new version, and a cell computed for a version stays valid.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path
from typing import NamedTuple

from omegaconf import OmegaConf

JUDGES = ("cages", "farms")
CAGE_KEYS = ("kind", "disturbance", "scenario", "cages", "seed", "mpc_cages")
FARM_KEYS = ("kind", "disturbance", "scenario", "farms", "every", "n_weighed", "cv", "seed", "truth", "mpc_farms")


class Task(NamedTuple):
    name: str
    version: int
    description: str
    train: tuple[str, ...]  # aquajax-train overrides
    judge: dict  # kind and its settings (CAGE_KEYS or FARM_KEYS)


def task_dir() -> Path:
    """``conf/task/`` of the project."""
    return Path(__file__).resolve().parents[2] / "conf" / "task"


def names() -> tuple[str, ...]:
    """Every task's name, sorted."""
    return tuple(sorted(p.stem for p in task_dir().glob("*.yaml")))


def load(name: str) -> Task:
    """The task ``name``; ValueError (one line) for an unknown task or a malformed file."""
    if name not in names():
        raise ValueError(f"task={name!r} is unknown; allowed: {list(names())}")
    raw = OmegaConf.to_container(OmegaConf.load(task_dir() / f"{name}.yaml"))
    missing = sorted({"version", "description", "train", "judge"} - set(raw))
    if missing:
        raise ValueError(f"conf/task/{name}.yaml lacks {missing}")
    judge = dict(raw["judge"])
    if judge.get("kind") not in JUDGES:
        raise ValueError(f"conf/task/{name}.yaml: judge.kind={judge.get('kind')!r}; allowed: {list(JUDGES)}")
    allowed = CAGE_KEYS if judge["kind"] == "cages" else FARM_KEYS
    unknown = sorted(set(judge) - set(allowed))
    if unknown:
        raise ValueError(f"conf/task/{name}.yaml: judge keys {unknown} are unknown; allowed: {list(allowed)}")
    if not (isinstance(raw["version"], int) and raw["version"] >= 1):
        raise ValueError(f"conf/task/{name}.yaml: version={raw['version']!r} must be a whole number >= 1")
    return Task(name, raw["version"], str(raw["description"]), tuple(raw["train"]), judge)


def content_hash(task: Task) -> str:
    """sha256 (first 16 hex digits) of the task's content: everything but its version."""
    content = {"description": task.description, "train": list(task.train), "judge": task.judge}
    return hashlib.sha256(json.dumps(content, sort_keys=True).encode()).hexdigest()[:16]
