"""The one training cycle every learner runs between its jitted chunks: resume, then chunk by
chunk train, checkpoint, report progress and honour a requested stop.

The tabular trainer (:func:`aquajax.training.runner.fit`, in this process or in each pinned
process) and rejax's agents (:func:`aquajax.experiment.deeprun.fit`) both run :func:`run_chunks`
with a :class:`Progress`; what a chunk is, what a checkpoint holds and what the progress line
says are theirs. Nothing here is jitted: these are the Python steps between compiled calls.
"""

from __future__ import annotations

import logging
import sys
import time
from collections.abc import Callable
from pathlib import Path

from aquajax.training import checkpoint as ckpt

log = logging.getLogger("aquajax.training.runner")


class Interrupted(Exception):
    """Training stopped between two chunks on request; the checkpoint holds its state."""

    def __init__(self, episodes: int, total: int, path: Path | None, unit: str = "episodes"):
        super().__init__(f"interrupted after {episodes}/{total} {unit}")
        self.episodes, self.total, self.path, self.unit = episodes, total, path, unit


class Progress:
    """Progress between chunks: a tqdm bar on a terminal, a log line every tenth of the run otherwise.

    ``done`` counts ``unit`` (episodes, env steps); its rate and ETA leave out the first chunk of
    the call (compilation)."""

    def __init__(self, total: int, n_chunks: int, enabled: bool, start: int, unit: str = "episodes"):
        self.total, self.enabled, self.unit = total, enabled, unit
        self.every = max(1, n_chunks // 10)
        self.bar = None
        if enabled and sys.stderr.isatty():
            from tqdm import tqdm

            self.bar = tqdm(total=total, initial=start, unit=unit, desc="[aquajax] training", file=sys.stderr)
        self.t_steady, self.steady_from, self.calls = None, start, 0

    def update(self, done: int, detail: Callable[[], str] = str, last: bool = False) -> None:
        """Report after a chunk; ``detail()`` (e.g. the learning signal) is computed only when shown;
        ``last``: the run's final chunk (always logged)."""
        self.calls += 1
        now = time.perf_counter()
        if self.t_steady is None:  # first chunk of this call: compilation
            self.t_steady, self.steady_from = now, done
            rate = None
        else:
            rate = (done - self.steady_from) / max(now - self.t_steady, 1e-9)
        if not self.enabled:
            return
        rate_text = "compiling" if rate is None else f"{rate:,.0f} {self.unit}/s"
        eta = "" if not rate else f", ETA {(self.total - done) / rate:.0f} s"
        if self.bar is not None:
            self.bar.n = done
            self.bar.set_postfix_str(f"{rate_text}{eta}, {detail()}", refresh=True)
        elif self.calls % self.every == 0 or done >= self.total or last:
            log.info("[aquajax] %s %d/%d, %s%s, %s", self.unit, done, self.total, rate_text, eta, detail())

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


def resume(checkpoint: Path | None, fingerprint: str, expected: dict[str, list[int]]) -> dict | None:
    """The checkpoint's arrays if ``checkpoint`` exists (it must carry ``fingerprint`` and the
    ``expected`` shapes of its arrays, by name), else None: a fresh start."""
    if checkpoint is None or not Path(checkpoint).is_file():
        return None
    leaves, meta = ckpt.load(checkpoint)
    ckpt.check_compatible(meta, fingerprint, expected, Path(checkpoint))
    return leaves


def run_chunks(chunk: Callable[[int], bool], first: int, total: int, should_stop: Callable[[], bool] | None,
               stopped: Callable[[int], Interrupted]) -> int:
    """Chunks ``first`` to ``total - 1``: ``chunk(i)`` trains chunk ``i``, checkpoints and reports,
    and says whether a run still learns (False ends the loop early). After a chunk that leaves
    work, a ``should_stop()`` that says True raises ``stopped(i + 1)``. Returns the chunks done."""
    for i in range(first, total):
        if not chunk(i):
            return i + 1
        if should_stop is not None and i + 1 < total and should_stop():
            raise stopped(i + 1)
    return total
