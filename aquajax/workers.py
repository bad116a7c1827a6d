"""Train a batch of runs in one process per CPU core, each process pinned to its core.

    result = workers.fit(static, params, keys)      # a train.FitResult, as train.fit gives

On a CPU, XLA runs the trainer's step (some 40 kernels of a few microseconds each) much faster
in a process that sees one core than in one that sees several, where it splits kernels across
threads and hands work to its thread pool (README, "Speed"). Measured on this 2-core machine
(2026-12-16, 105 tank runs of the paper's grid, ``aquajax-bench``'s MDP): one process pinned to
a core trains 5.2e6-5.4e6 env-steps/s, two such processes side by side 5.4e6 each, and one
process using both cores (two host devices) 4.0e6-8.7e6 for 210 runs. So :func:`fit` cuts the
runs into one share per core (run r to share r mod n, which balances runs that stop early),
trains each share with :func:`aquajax.train.fit` in a new process pinned to its core before
JAX starts (one device), and joins the shares. Runs are independent, so every run's result is
the one it has in a single call (tested, and every metric of the paper study is unchanged).
``aquajax-study`` trains this way; ``aquajax-bench`` reports both speeds.

Only for a CPU backend on Linux (``os.sched_setaffinity``); elsewhere, and for a single core
or run, :func:`fit` is :func:`aquajax.train.fit` in this process.
"""

from __future__ import annotations

import importlib
import logging
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import jax
import numpy as np

from aquajax import checkpoint, devices, train

log = logging.getLogger(__name__)
ENV = "AQUAJAX_WORKERS"  # processes to train in; 1: train in this process


def worker_count(n_runs: int) -> int:
    """Processes :func:`fit` trains ``n_runs`` runs in: ``$AQUAJAX_WORKERS`` if set, else one per
    host device a command line makes (:func:`aquajax.devices.host_device_count`: one per core,
    or ``$AQUAJAX_HOST_DEVICES``); at most one per run; 1 (this process) off a CPU or without
    ``os.sched_setaffinity``."""
    value = os.environ.get(ENV)
    if value is not None and (not value.isdigit() or int(value) < 1):
        raise ValueError(f"{ENV}={value!r} must be a whole number >= 1")
    if not hasattr(os, "sched_setaffinity") or jax.default_backend() != "cpu":
        return 1
    wanted = int(value) if value is not None else devices.host_device_count()
    return max(1, min(wanted, n_runs))


def shares(n_runs: int, n_workers: int) -> list[np.ndarray]:
    """The runs of each worker: run r to worker r mod ``n_workers``."""
    return [np.arange(i, n_runs, n_workers) for i in range(n_workers)]


def fit(static: train.TrainStatic, params: train.TrainParams, keys: jax.Array, progress: bool = True,
        n_workers: int | None = None) -> train.FitResult:
    """:func:`aquajax.train.fit` of the batch, its runs shared over ``n_workers`` pinned processes
    (default :func:`worker_count`). The progress shown is that of the first worker's share.

    ``seconds`` is the wall time of the whole call (starting the processes included),
    ``compile_seconds`` the largest of the workers'."""
    n_runs = keys.shape[0]
    n_workers = worker_count(n_runs) if n_workers is None else n_workers
    if n_workers <= 1:
        return train.fit(static, params, keys, progress=progress)
    host = jax.tree_util.tree_map(np.asarray, (params, keys))
    runs = shares(n_runs, n_workers)
    log.info("[aquajax] training %d runs in %d processes, one per core", n_runs, n_workers)
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="aquajax-workers-") as tmp:
        programs, outs = [], []
        for i, rows in enumerate(runs):
            task, out = Path(tmp) / f"task{i}.npz", Path(tmp) / f"result{i}.npz"
            share = jax.tree_util.tree_map(lambda x, r=rows: x[r], host)
            write_tree(task, (jax.config.jax_compilation_cache_dir, static, share, progress and i == 0))
            programs.append(f"from pathlib import Path; from aquajax import workers; "
                            f"workers._worker(Path({str(task)!r}), Path({str(out)!r}))")
            outs.append(out)
        procs = start_pinned(programs)
        try:
            codes = [proc.wait() for proc in procs]
        finally:  # interrupted: no worker outlives the call
            for proc in procs:
                if proc.poll() is None:
                    proc.kill()
        failed = [i for i, code in enumerate(codes) if code != 0]
        if failed:
            raise RuntimeError(f"training worker(s) {failed} exited with code(s) {[codes[i] for i in failed]}; "
                               "their errors are printed above")
        parts = [read_tree(out) for out in outs]
    for i, part in enumerate(parts):
        log.info("[aquajax] worker %d: %d runs in %.0f s (compiling %.1f s)", i, len(runs[i]), part.seconds,
                 part.compile_seconds)
    return _join(parts, runs, n_runs, time.perf_counter() - t0)


def start_pinned(programs: list[str], **popen) -> list[subprocess.Popen]:
    """Start ``python -c`` on each of ``programs``, the i-th pinned to the i-th core this process may
    use (cycling through them) before it imports JAX, with one host device (:func:`worker_env`)."""
    cpus = sorted(os.sched_getaffinity(0))
    pin = "import os; os.sched_setaffinity(0, {{{}}}); "
    return [subprocess.Popen([sys.executable, "-c", pin.format(cpus[i % len(cpus)]) + code], env=worker_env(), **popen)
            for i, code in enumerate(programs)]


def worker_env() -> dict:
    """A worker's environment: this one's, with one host device (the worker sees one core)."""
    env = dict(os.environ)
    env[devices.ENV] = "1"
    env["XLA_FLAGS"] = " ".join(f for f in env.get("XLA_FLAGS", "").split() if not f.startswith(devices.FLAG))
    return env


def _worker(task: Path, out: Path) -> None:
    """A worker process (pinned to its core before JAX started): train the share in ``task``,
    write its FitResult to ``out`` (:func:`write_tree`)."""
    devices.use_all_cores()
    cache, static, share, progress = read_tree(task)
    if cache:
        jax.config.update("jax_compilation_cache_dir", cache)
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    logging.getLogger("jax._src.xla_bridge").setLevel(logging.WARNING)
    params, keys = jax.tree_util.tree_map(jax.numpy.asarray, share)
    result = train.fit(static, params, keys, progress=progress)
    write_tree(out, result)


def write_tree(path: Path, tree) -> None:
    """Write a tree of aquajax NamedTuples, tuples, scalars, strings, None and arrays to an ``.npz``
    (:func:`aquajax.checkpoint.save`): its arrays, and its structure as JSON (no pickle:
    :func:`read_tree` builds only aquajax types)."""
    arrays: dict[str, np.ndarray] = {}

    def encode(x):
        if x is None or isinstance(x, (bool, int, float, str)):
            return x
        if isinstance(x, np.generic):
            return x.item()
        if isinstance(x, tuple) and hasattr(x, "_fields"):
            kind = type(x)
            if not kind.__module__.startswith("aquajax."):
                raise TypeError(f"write_tree: {kind.__module__}.{kind.__qualname__} is not an aquajax type")
            return {"type": f"{kind.__module__}:{kind.__qualname__}",
                    "fields": {k: encode(v) for k, v in x._asdict().items()}}
        if isinstance(x, tuple):
            return {"tuple": [encode(v) for v in x]}
        arrays[f"a{len(arrays)}"] = np.asarray(x)
        return {"array": f"a{len(arrays) - 1}"}

    structure = encode(tree)
    checkpoint.save(path, arrays, {"structure": structure})


def read_tree(path: Path):
    """The tree :func:`write_tree` wrote to ``path`` (arrays as numpy arrays)."""
    arrays, meta = checkpoint.load(path)

    def decode(x):
        if not isinstance(x, dict):
            return x
        if "array" in x:
            return arrays[x["array"]]
        if "tuple" in x:
            return tuple(decode(v) for v in x["tuple"])
        module, name = x["type"].split(":")
        if not module.startswith("aquajax."):
            raise TypeError(f"read_tree: {module}.{name} is not an aquajax type")
        return getattr(importlib.import_module(module), name)(**{k: decode(v) for k, v in x["fields"].items()})

    return decode(meta["structure"])


def _join(parts: list[train.FitResult], runs: list[np.ndarray], n_runs: int, seconds: float) -> train.FitResult:
    """One FitResult of the whole batch from the workers' (``runs[i]``: the batch rows of part i)."""
    back = np.argsort(np.concatenate(runs))  # for each batch row, its row in the parts joined
    state = train.select_runs(train.join_runs([p.state for p in parts]), back)
    episodes = max(p.policy_changes.shape[1] for p in parts)
    changes = np.concatenate([np.pad(p.policy_changes, ((0, 0), (0, episodes - p.policy_changes.shape[1])),
                                     constant_values=-1) for p in parts])[back]
    steps = np.concatenate([p.env_steps for p in parts])[back]
    return train.FitResult(state=state, policy_changes=changes, seconds=seconds,
                           compile_seconds=max(p.compile_seconds for p in parts), env_steps=steps)
