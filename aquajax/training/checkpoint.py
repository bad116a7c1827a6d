"""Checkpoints of a training batch: the whole ``TrainState`` between jitted chunks, atomically.

One ``.npz`` file holds every leaf of the state (tables, keys, episode counters,
stopping state), the per-episode policy-change log so far, and a JSON header
with the run's fingerprint (a hash of its resolved settings) and the leaves'
shapes. It is written to a temporary file, flushed and fsynced, then renamed
over the previous checkpoint, so a kill at any moment leaves either the old
or the new checkpoint whole. Resuming continues with the same chunk function
from the saved state, so the result is bit for bit that of an uninterrupted run.

npz + json rather than orbax-checkpoint, by measurement
(``scripts/bench_checkpoint.py``, this 2-core machine): the default run's state
saves in 4 ms and loads in 3 ms (orbax: 32 and 18 ms); at 1024 runs (170 MB)
saves are alike (229 against 208 ms) and loading is five times faster (124
against 654 ms). The state is a handful of dense arrays written by one process
between chunks, which needs none of orbax's sharding or asynchronous saving,
nor its import (1.4 s) and dependencies (tensorstore among them).
"""

from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path
from typing import Any

import numpy as np

FILENAME = "checkpoint.npz"


def _path_name(path) -> str:
    return ".".join(str(getattr(k, "name", getattr(k, "key", getattr(k, "idx", k)))) for k in path)


def by_path(tree, prefix: str) -> dict[str, np.ndarray]:
    """``tree``'s leaves as arrays named by their path after ``prefix``, e.g. ``state.learner.q``."""
    import jax

    return {prefix + _path_name(path): np.asarray(x) for path, x in jax.tree_util.tree_flatten_with_path(tree)[0]}


def from_paths(template, leaves: dict[str, np.ndarray], prefix: str):
    """``template``'s structure with the arrays of ``leaves`` (named as :func:`by_path` names them)."""
    import jax
    import jax.numpy as jnp

    paths, treedef = jax.tree_util.tree_flatten_with_path(template)
    return jax.tree_util.tree_unflatten(treedef, [jnp.asarray(leaves[prefix + _path_name(p)]) for p, _ in paths])


def fingerprint(settings: Any) -> str:
    """A short hash of JSON-ready ``settings``: equal settings, equal fingerprint."""
    text = json.dumps(settings, sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def save(path: Path, leaves: dict[str, np.ndarray], meta: dict) -> None:
    """Write ``leaves`` (name -> array) and the JSON ``meta`` to ``path`` atomically."""
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    header = dict(meta, shapes={k: list(np.shape(v)) for k, v in leaves.items()})
    with tmp.open("wb") as handle:
        np.savez(handle, __meta__=np.array(json.dumps(header)), **leaves)
        handle.flush()
        os.fsync(handle.fileno())
    os.replace(tmp, path)
    directory = os.open(path.parent, os.O_RDONLY)
    try:
        os.fsync(directory)
    finally:
        os.close(directory)


def load(path: Path) -> tuple[dict[str, np.ndarray], dict]:
    """(leaves, meta) of a checkpoint written by :func:`save`."""
    with np.load(Path(path)) as data:
        meta = json.loads(str(data["__meta__"]))
        leaves = {k: data[k] for k in data.files if k != "__meta__"}
    return leaves, meta


def check_compatible(meta: dict, expected_fingerprint: str, shapes: dict[str, list[int]], path: Path) -> None:
    """Raise ValueError (one line) when a checkpoint belongs to another configuration or shape."""
    if meta.get("fingerprint") != expected_fingerprint:
        raise ValueError(
            f"checkpoint {path} was written by another configuration (fingerprint {meta.get('fingerprint')}, "
            f"this run {expected_fingerprint}); rerun with the same settings, or pass overwrite=true"
        )
    stored = meta.get("shapes", {})
    for name, shape in shapes.items():
        if stored.get(name) != list(shape):
            raise ValueError(
                f"checkpoint {path} holds {name} of shape {stored.get(name)}, this run needs {list(shape)}; "
                f"pass overwrite=true to start again"
            )
