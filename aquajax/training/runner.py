"""Where runs train: the run axis of a batch, its parts over devices, and pinned processes.

One module owns the run axis of a batch of runs (split, pad, select, join, compaction of
stopped runs) and their placement. :func:`fit` trains a batch in jitted chunks of
:func:`aquajax.training.train.make_train`, reporting progress and checkpointing between chunks:

    result = runner.fit(static, params, keys)     # a FitResult: final state, logs, timings

- **Pinned processes**, the one placement on a CPU (``processes`` > 1, the default of
  aquajax-train, aquajax-study and aquajax-bench on a multi-core CPU: see :func:`process_count`;
  :mod:`aquajax.training.devices`): the runs are shared over that
  many processes of a ``concurrent.futures.ProcessPoolExecutor``, each pinned to one core before
  JAX starts (one device), each training its share with :func:`fit` and checkpointing it to a
  file of its own, and joined. They log through this process and die with it (Linux). On a CPU, XLA runs the
  trainer's step (a few dozen kernels of a few microseconds each) much faster in a process that
  sees one core than in one that sees several (measured on this 2-core machine, 105 tank runs
  of the paper's grid: one pinned process 5.2e6-5.4e6 env-steps/s, two side by side 5.4e6 each,
  one process using both cores 4.0e6-8.7e6 for 210 runs).
- **Devices**, where a process has several (GPUs, TPUs): the batch is cut into parts of at most
  :data:`PART_RUNS` runs over the local devices, their chunks dispatched asynchronously so that
  the devices work at once (a CPU process has one device, one part per :data:`PART_RUNS` runs).

Runs are independent: a run's result does not depend on the devices, the parts or the
processes it trains in (tested).
"""

from __future__ import annotations

import contextlib
import logging
import multiprocessing
import os
import sys
import time
from collections.abc import Callable
from concurrent import futures
from pathlib import Path
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from aquajax.training import checkpoint as ckpt
from aquajax.training import devices as host
from aquajax.training import loop
from aquajax.training.loop import Interrupted  # callers catch it as runner.Interrupted
from aquajax.training.train import EpisodeLog, TrainParams, TrainState, TrainStatic, make_train, run_axes, table_states

Array = jax.Array
log = logging.getLogger(__name__)
ENV = "AQUAJAX_WORKERS"  # processes to train in; 1: train in this process
HOST_DEVICES_FLAG = "--xla_force_host_platform_device_count"  # several CPU devices in one process (tests)


def _map_runs(fn, tree, *rest):
    """``fn(x, *others, axis)`` on every leaf, ``axis`` its run axis (a TrainState's
    :func:`~aquajax.training.train.run_axes`, else 0)."""
    if isinstance(tree, TrainState):
        return jax.tree_util.tree_map(
            lambda axis, *subs: jax.tree_util.tree_map(lambda *x: fn(*x, axis), *subs), run_axes(tree), tree, *rest)
    return jax.tree_util.tree_map(lambda *x: fn(*x, 0), tree, *rest)


def split_runs(tree, devices: list) -> list:
    """``tree`` (a TrainState, or a pytree with a leading run axis) cut into one equal slice of
    runs per device, each placed on its device. R must be a multiple of the number of devices."""
    n = len(devices)

    def part(i):
        def cut(x, axis):
            size = x.shape[axis] // n
            return jax.device_put(_host(x)[(slice(None),) * axis + (slice(i * size, (i + 1) * size),)], devices[i])
        return _map_runs(cut, tree)

    return [part(i) for i in range(n)]


# The run-axis helpers below copy on the host with numpy: the same values bit for bit, and no
# eager XLA operation to compile for each leaf's shape (about 70 compilations, 4 s, per fit).
def _host(x) -> np.ndarray:
    return np.asarray(x)


def join_runs(trees: list):
    """The slices of :func:`split_runs` (or any states of the same structure) back in one, on the host."""
    return _map_runs(lambda *xs: np.concatenate([_host(x) for x in xs[:-1]], axis=xs[-1]), *trees)


def pad_runs(tree, n: int):
    """The first ``n`` runs of every leaf, or, for ``n`` above R, the last run repeated up to ``n``
    (on the host)."""
    def fit_to(x, axis):
        x = _host(x)
        have = x.shape[axis]
        if n <= have:
            return x[(slice(None),) * axis + (slice(0, n),)]
        extra = np.repeat(x[(slice(None),) * axis + (slice(have - 1, have),)], n - have, axis=axis)
        return np.concatenate([x, extra], axis=axis)

    return _map_runs(fit_to, tree)


def select_runs(tree, rows):
    """Runs ``rows`` (a slice or an index array) of a batch's state (or run-leading pytree), on the host."""
    rows = rows if isinstance(rows, slice) else _host(rows)
    return _map_runs(lambda x, axis: _host(x)[(slice(None),) * axis + (rows,)], tree)


def place_runs(whole, rows, part):
    """``whole`` with its runs ``rows`` replaced by those of ``part`` (same structure), on the host."""
    rows = rows if isinstance(rows, slice) else _host(rows)

    def put(x, y, axis):
        out = np.array(x)
        out[(slice(None),) * axis + (rows,)] = _host(y)
        return out

    return _map_runs(put, whole, part)


class FitResult(NamedTuple):
    state: TrainState  # the batch's final training state
    policy_changes: np.ndarray  # (R, episodes run), -1 after a run stopped
    seconds: float  # wall time of the chunks run in this call, compilation included
    compile_seconds: float  # time of the first chunk beyond the steady per-chunk time
    env_steps: np.ndarray  # (R,), int64, env steps each run learnt from (resumed runs: all of them)


def _state_leaves(state: TrainState, changes: np.ndarray, steps: np.ndarray, chunks_done: int) -> dict:
    """A checkpoint's arrays: the state's leaves by their path (``state.learner.q``, ...) and the logs."""
    leaves = ckpt.by_path(state, "state.")
    leaves["policy_changes"] = changes
    leaves["env_steps"] = steps
    leaves["chunks_done"] = np.asarray(chunks_done)
    return leaves


def fit(
    static: TrainStatic,
    params: TrainParams,
    keys: Array,
    progress: bool = True,
    checkpoint: Path | None = None,
    fingerprint: str = "",
    should_stop: Callable[[], bool] | None = None,
    probe: Callable[[TrainState, TrainParams], str] | None = None,
    devices=None,
    compact_from: int = 16,
    processes: int = 1,
) -> FitResult:
    """Train a batch of R runs (``params`` leaves and ``keys`` (R,) lead with the run axis) in jitted
    chunks until every run has met its stopping rule or spent its episodes.

    - ``progress``: episodes done, runs stopped, episodes/s, ETA and ``probe(state, params)``'s
      learning signal (a bar on a terminal, log lines otherwise).
    - ``checkpoint``: the whole state is written there after every chunk (:mod:`aquajax.training.checkpoint`)
      and resumed from it if it exists (it must carry ``fingerprint`` and this batch's shapes).
    - ``should_stop``: polled after every chunk; True checkpoints and raises :class:`Interrupted`.
    - ``devices`` (default: all local ones): parts of at most :data:`PART_RUNS` runs over them.
    - ``compact_from``: once at most half the runs of a working batch of at least this many still
      learn, the stopped ones leave it (0: never); results are the same.
    - ``processes`` > 1: the runs shared over pinned processes (:func:`fit_in_processes`;
      ``devices`` is then not used, ``probe`` must pickle). A checkpoint left by another number of
      processes decides it instead (:func:`checkpoint_processes`).
    """
    processes = checkpoint_processes(checkpoint, processes)
    if processes > 1:
        return fit_in_processes(static, params, keys, processes, progress, checkpoint, fingerprint, should_stop,
                                compact_from, probe)
    _check_batch(static, keys.shape[0], compact_from)
    devices = list(jax.local_devices() if devices is None else devices)
    return _fit_here(static, params, keys, progress, _Keep(checkpoint, fingerprint, probe, compact_from, devices),
                     should_stop)


def _fit_here(static: TrainStatic, params: TrainParams, keys: Array, progress: bool, keep: _Keep,
              should_stop: Callable[[], bool] | None) -> FitResult:
    """:func:`fit` in this process: resume, then chunk after chunk until every run stops
    (:func:`aquajax.training.loop.run_chunks`)."""
    n_runs, checkpoint = keys.shape[0], keep.checkpoint
    init, run_chunk, _ = make_train(static)
    state, changes, steps, chunks_done = _resume(jax.jit(init)(keys, params), checkpoint, keep.fingerprint)
    chunk = jax.jit(run_chunk, donate_argnums=0)
    batch = Working(state, params, np.flatnonzero(~np.asarray(state.stopped)), keep.devices)
    n_chunks = -(-static.episodes // static.chunk)
    bar = loop.Progress(static.episodes, n_chunks, progress, int(np.asarray(state.episode).max()))
    logs, t_start, first, done = [changes], time.perf_counter(), 0.0, 0

    def one(i: int) -> bool:
        nonlocal state, batch, steps, first, done
        if batch.size == 0:
            return False
        t0 = time.perf_counter()
        log_chunk = batch.run(chunk)
        logs.append(batch.per_run(log_chunk.policy_changes.T, n_runs, -1))  # (R, chunk)
        steps = steps + batch.per_run(log_chunk.env_steps.astype(np.int64).sum(axis=0), n_runs, 0)
        if i == chunks_done:
            first = time.perf_counter() - t0
        learning = ~batch.field("stopped")
        state, batch, done = _after_chunk(state, params, batch, learning, (logs, steps, i + 1), bar, keep)
        return bool(learning.any())

    try:
        loop.run_chunks(one, chunks_done, n_chunks, should_stop,
                        lambda _: loop.Interrupted(done, static.episodes, checkpoint))
    finally:
        bar.close()
    return _result(batch.merged(state), logs, steps, time.perf_counter() - t_start, first)


class _Keep(NamedTuple):
    """What :func:`fit` does between chunks."""

    checkpoint: Path | None
    fingerprint: str
    probe: Callable[[TrainState, TrainParams], str] | None
    compact_from: int
    devices: list


def _after_chunk(state: TrainState, params: TrainParams, batch: Working, learning: np.ndarray, record, bar,
                 keep: _Keep):
    """Checkpoint, report progress and compact the working batch after a chunk; ``record`` is
    (logs, env steps, chunks done). Returns the whole batch's state, the working batch and the
    most episodes a run has trained."""
    logs, steps, chunks = record
    # Compact once at most half of a working batch of >= compact_from runs still learns.
    shrink = learning.any() and 0 < keep.compact_from <= batch.size and 2 * int(learning.sum()) <= batch.size
    if keep.checkpoint is not None or keep.probe is not None or shrink:
        state = batch.merged(state)
    if keep.checkpoint is not None:
        ckpt.save(keep.checkpoint, _state_leaves(state, np.concatenate(logs, axis=1), steps, chunks),
                  {"fingerprint": keep.fingerprint})
    done = max(int(np.asarray(state.episode).max()), int(batch.field("episode").max()))
    n_runs, stopped = len(state.episode), len(state.episode) - int(learning.sum())
    signal = (lambda: keep.probe(state, params)) if keep.probe else str
    bar.update(done, lambda: f"stopped {stopped}/{n_runs}, {signal()}", last=stopped == n_runs)
    if shrink:
        batch = Working(state, params, batch.live[learning], keep.devices)
    return state, batch, done


def _check_batch(static: TrainStatic, n_runs: int, compact_from: int) -> None:
    """Raise ValueError (one line) on a batch :func:`fit` cannot train."""
    n_entries = n_runs * table_states(static) * static.env.n_actions
    if n_entries >= 2**31:
        raise ValueError(
            f"{n_runs} runs x {table_states(static)} states x {static.env.n_actions} actions = "
            f"{n_entries} table entries exceed the int32 index range; train fewer runs per call"
        )
    if not (isinstance(compact_from, int) and compact_from >= 0):
        raise ValueError(f"compact_from={compact_from!r} must be an integer >= 0 (0: never compact)")


def _resume(state: TrainState, checkpoint: Path | None, fingerprint: str):
    """(state, policy changes (R, episodes), env steps (R,), chunks done): ``state`` afresh, or
    the checkpoint's if there is one (it must carry ``fingerprint`` and this batch's shapes)."""
    n_runs = state.episode.shape[0]
    changes, steps = np.full((n_runs, 0), -1, np.int32), np.zeros(n_runs, np.int64)
    expected = {k: list(np.shape(v)) for k, v in _state_leaves(state, changes, steps, 0).items()
                if k.startswith("state.")}
    leaves = loop.resume(checkpoint, fingerprint, expected)
    if leaves is None:
        return state, changes, steps, 0
    state = ckpt.from_paths(state, leaves, "state.")
    log.info("resuming from %s after %d episodes", checkpoint, int(np.asarray(state.episode).max()))
    return state, leaves["policy_changes"], np.asarray(leaves["env_steps"], np.int64), int(leaves["chunks_done"])


def _result(state: TrainState, logs: list, steps: np.ndarray, seconds: float, first: float) -> FitResult:
    """The FitResult of a call whose chunks took ``seconds``, the first of them ``first``."""
    n_new = len(logs) - 1
    steady = (seconds - first) / max(n_new - 1, 1)
    compile_seconds = max(first - steady, 0.0) if n_new > 1 else first
    changes = np.concatenate(logs, axis=1)[:, : int(np.asarray(state.episode).max())]
    return FitResult(state=state, policy_changes=changes, seconds=seconds, compile_seconds=compile_seconds,
                     env_steps=steps)


# Most runs one jitted chunk call trains: a larger batch is cut into parts of at most this many
# runs, dispatched one after the other on each device. Measured with aquajax-bench on 2 devices
# (cage_16384x1): 2.6e7-2.9e7 env-steps/s in parts of 2048 runs against 1.5e7-2.3e7 in one part
# per device, whose tables' rows for one state no longer fit the caches together; pinned to one
# core, 4096 cage runs (one env each): 1.82e7-1.87e7 in parts of 512 or 1024 runs, 1.6e7-1.66e7
# in parts of 2048 (1024 tank runs: 9.7e6-1.0e7 in parts of 256, 512 or 1024).
PART_RUNS = 1024


def part_devices(n_runs: int, devices: list) -> list:
    """The device of each part a batch of ``n_runs`` is cut into: every device in turn, as many
    times as parts of at most :data:`PART_RUNS` runs need."""
    rounds = max(1, -(-n_runs // (PART_RUNS * len(devices))))
    return [d for _ in range(rounds) for d in devices]


class Working:
    """The runs of a batch that :func:`fit` still trains, cut into parts over the devices
    (:func:`part_devices`).

    ``live`` are their indices in the batch; the parts hold them first, then the last
    one repeated up to a multiple of the number of parts.
    """

    def __init__(self, state: TrainState, params: TrainParams, live: np.ndarray, devices: list):
        self.live, self.size = live, len(live)
        devices = part_devices(self.size, devices)
        padded = -(-self.size // len(devices)) * len(devices)
        if self.size:
            self.parts = split_runs(pad_runs(select_runs(state, live), padded), devices)
            self.params = split_runs(pad_runs(select_runs(params, live), padded), devices)

    def run(self, chunk) -> EpisodeLog:
        """One chunk on every device at once; the log's leaves (chunk, padded runs), on the host."""
        out = [chunk(s, p) for s, p in zip(self.parts, self.params, strict=True)]
        self.parts = [s for s, _ in out]
        return jax.tree_util.tree_map(lambda *x: np.concatenate(x, axis=1), *[lg for _, lg in out])

    def field(self, name: str) -> np.ndarray:
        """One (live,) field of the working runs, on the host."""
        return np.concatenate([np.asarray(getattr(p, name)) for p in self.parts])[: self.size]

    def per_run(self, values: np.ndarray, n_runs: int, fill) -> np.ndarray:
        """``values`` of the working runs (padded runs first axis) at their places in the whole batch."""
        out = np.full((n_runs,) + values.shape[1:], fill, values.dtype)
        out[self.live] = values[: self.size]
        return out

    def merged(self, state: TrainState) -> TrainState:
        """``state`` of the whole batch with the working runs' rows replaced by theirs."""
        if not self.size:
            return state
        return place_runs(state, self.live, select_runs(join_runs(self.parts), slice(0, self.size)))


def process_count(n_runs: int) -> int:
    """Pinned processes the commands train ``n_runs`` runs in: ``$AQUAJAX_WORKERS`` if set (1: this
    process), else one per core this process may use; at most one per run; 1 (this process) off a
    CPU, without ``os.sched_setaffinity``, or in a process that ``multiprocessing`` started (e.g. a
    joblib launcher's worker: the launcher already spreads its jobs over the cores)."""
    value = os.environ.get(ENV)
    if value is not None and (not value.isdigit() or int(value) < 1):
        raise ValueError(f"{ENV}={value!r} must be a whole number >= 1")
    nested = multiprocessing.parent_process() is not None
    if nested or not hasattr(os, "sched_setaffinity") or jax.default_backend() != "cpu":
        return 1
    wanted = int(value) if value is not None else host.core_count()
    return max(1, min(wanted, n_runs))


def shares(n_runs: int, n: int) -> list[np.ndarray]:
    """The runs of each of ``n`` processes: run r to process r mod ``n`` (balances runs that stop early)."""
    return [np.arange(i, n_runs, n) for i in range(n)]


def share_checkpoint(path: Path, i: int, n: int) -> Path:
    """The checkpoint file of share ``i`` of ``n`` beside ``path``."""
    path = Path(path)
    return path.with_name(f"{path.stem}.share{i}of{n}{path.suffix}")


def checkpoint_processes(path: Path | None, processes: int) -> int:
    """The processes to resume the checkpoint ``path`` in: those that wrote it (1 for ``path``
    itself, n for its share files of n, :func:`share_checkpoint`), else ``processes``."""
    if path is None:
        return processes
    path = Path(path)
    if path.is_file():
        return 1
    found = sorted(path.parent.glob(f"{path.stem}.share*of*{path.suffix}"))
    counts = {int(p.stem.rsplit("of", 1)[1]) for p in found if p.stem.rsplit("of", 1)[1].isdigit()}
    if len(counts) > 1:
        raise ValueError(f"{path.parent} holds share checkpoints of {sorted(counts)} processes; keep one set")
    return counts.pop() if counts else processes


_STOP = None  # in a pinned process: its pool's stop event (set by the parent's should_stop)
_BARRIER = None  # in a pinned process: its pool's barrier (:func:`together`)


def _pin(cores, stop, barrier, cache_dir: str | None, records) -> None:
    """A pinned process's initializer: one core, one host device, before JAX starts computing;
    its log records go to the parent (``records``, a queue), which logs them as its own."""
    global _STOP, _BARRIER
    import logging.handlers
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent decides when to stop
    _die_with_parent()
    os.sched_setaffinity(0, {cores.get()})
    flags = [f for f in os.environ.get("XLA_FLAGS", "").split() if not f.startswith(HOST_DEVICES_FLAG)]
    os.environ["XLA_FLAGS"] = " ".join(flags)  # one device, whatever the parent was given
    if cache_dir:
        jax.config.update("jax_compilation_cache_dir", cache_dir)
        jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.0)
    root = logging.getLogger()
    root.handlers[:] = [logging.handlers.QueueHandler(records)]
    root.setLevel(logging.INFO)
    logging.getLogger("jax._src.xla_bridge").setLevel(logging.WARNING)
    _STOP, _BARRIER = stop, barrier


def _die_with_parent() -> None:
    """On Linux, have the kernel kill this process when its parent dies (even by SIGKILL), so that
    a killed command leaves nothing training; elsewhere nothing."""
    if not sys.platform.startswith("linux"):
        return
    import ctypes
    import signal

    PR_SET_PDEATHSIG = 1
    ctypes.CDLL(None, use_errno=True).prctl(PR_SET_PDEATHSIG, signal.SIGKILL)
    if os.getppid() == 1:  # the parent died before the call
        os._exit(1)


@contextlib.contextmanager
def pinned(processes: int):
    """A ``concurrent.futures.ProcessPoolExecutor`` of ``processes`` spawned processes, each pinned
    to one core (cycling through the cores this process may use) with one host device, dying with
    this process, their logging forwarded to this process's handlers (the console, a command's
    log file); yields (pool, stop event). Submit at most ``processes`` calls, so that each runs in
    its own process (:func:`together` needs it). On an error the stop event is set and the pool
    waits for its calls, which stop after their current chunk."""
    import logging.handlers

    context = multiprocessing.get_context("spawn")
    cores, stop, barrier, records = context.Queue(), context.Event(), context.Barrier(processes), context.Queue()
    cpus = sorted(os.sched_getaffinity(0))
    for i in range(processes):
        cores.put(cpus[i % len(cpus)])
    handlers = logging.getLogger().handlers or [logging.lastResort]
    listener = logging.handlers.QueueListener(records, *handlers, respect_handler_level=True)
    listener.start()
    pool = futures.ProcessPoolExecutor(processes, mp_context=context, initializer=_pin,
                                       initargs=(cores, stop, barrier, jax.config.jax_compilation_cache_dir,
                                                 records))
    try:
        yield pool, stop
    except BaseException:
        stop.set()
        raise
    finally:
        pool.shutdown(wait=True, cancel_futures=True)
        listener.stop()


def together() -> None:
    """In a call of a :func:`pinned` pool: wait until every process of the pool is here (e.g. to
    start timing at once)."""
    _BARRIER.wait()


def map_in_processes(fn: Callable, items: list, processes: int) -> list:
    """``[fn(item) for item in items]``, the calls shared over ``processes`` :func:`pinned`
    processes (each takes the next item left); in this process when ``processes`` is 1. ``fn``
    and the items must pickle (a module-level function, host arrays)."""
    if processes <= 1 or len(items) <= 1:
        return [fn(item) for item in items]
    with pinned(min(processes, len(items))) as (pool, _):
        return list(pool.map(fn, items))


def _fit_share(static, params, keys, progress, checkpoint, fingerprint, compact_from, probe):
    """Train one share in a pinned process; its FitResult on the host (numpy), or the episodes
    done if the parent asked to stop."""
    params, keys = jax.tree_util.tree_map(jnp.asarray, (params, keys))
    try:
        result = fit(static, params, keys, progress=progress, checkpoint=checkpoint, fingerprint=fingerprint,
                     should_stop=_STOP.is_set, probe=probe, compact_from=compact_from)
    except Interrupted as stopped:
        return stopped.episodes
    return result._replace(state=jax.tree_util.tree_map(np.asarray, result.state))


def fit_in_processes(static: TrainStatic, params: TrainParams, keys: Array, processes: int, progress: bool = True,
                     checkpoint: Path | None = None, fingerprint: str = "", should_stop=None,
                     compact_from: int = 16, probe=None) -> FitResult:
    """:func:`fit` of the batch, its runs shared over ``processes`` pinned processes
    (``concurrent.futures.ProcessPoolExecutor``, spawned). Each share checkpoints to its own
    file (:func:`share_checkpoint`, removed once training is complete) and resumes from it;
    ``should_stop`` is polled while they train and stops them all after their current chunk.
    The progress shown is the first share's, ``probe`` of its runs. ``seconds`` is the wall time of the whole call
    (starting the processes included), ``compile_seconds`` the largest of the shares'."""
    n_runs = keys.shape[0]
    runs = shares(n_runs, processes)
    host_tree = jax.tree_util.tree_map(np.asarray, (params, keys))
    paths = [None if checkpoint is None else share_checkpoint(checkpoint, i, processes) for i in range(processes)]
    log.info("[aquajax] training %d runs in %d processes, one per core (progress: the first one's share)",
             n_runs, processes)
    t0 = time.perf_counter()
    with pinned(processes) as (pool, stop):
        jobs = [pool.submit(_fit_share, static, *jax.tree_util.tree_map(lambda x, r=rows: x[r], host_tree),
                            progress and i == 0, paths[i], f"{fingerprint} share {i} of {processes}", compact_from,
                            probe if progress and i == 0 else None)
                for i, rows in enumerate(runs)]
        while futures.wait(jobs, timeout=0.2).not_done:
            if should_stop is not None and should_stop():
                stop.set()
        parts = [job.result() for job in jobs]
    if any(isinstance(part, int) for part in parts):
        raise Interrupted(max(p for p in parts if isinstance(p, int)), static.episodes, checkpoint)
    for path in paths:
        if path is not None:
            path.unlink(missing_ok=True)
    return _join(parts, runs, time.perf_counter() - t0)


def _join(parts: list[FitResult], runs: list[np.ndarray], seconds: float) -> FitResult:
    """One FitResult of the whole batch from the shares' (``runs[i]``: the batch rows of share i)."""
    back = np.argsort(np.concatenate(runs))  # for each batch row, its row in the shares joined
    episodes = max(p.policy_changes.shape[1] for p in parts)
    changes = np.concatenate([np.pad(p.policy_changes, ((0, 0), (0, episodes - p.policy_changes.shape[1])),
                                     constant_values=-1) for p in parts])[back]
    return FitResult(state=select_runs(join_runs([p.state for p in parts]), back), policy_changes=changes,
                     seconds=seconds, compile_seconds=float(max(p.compile_seconds for p in parts)),
                     env_steps=np.concatenate([p.env_steps for p in parts])[back])
