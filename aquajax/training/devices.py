"""The cores a command trains on, and JAX's persistent compilation cache.

On a CPU the commands train in pinned processes, one per core (:func:`aquajax.training.runner.process_count`):
XLA:CPU runs the trainer's small kernels faster in a process that sees one core than in one that
sees several, and this is the one way the commands use several cores. Each process has JAX's
one CPU device. Off a CPU (a GPU or TPU) a command trains in its own process and the runner
splits a batch's runs over the local devices.

``aquajax-train`` and ``aquajax-study`` also keep JAX's persistent compilation cache
(:func:`use_compilation_cache`), so a rerun loads the compiled programs instead of compiling
them again. ``aquajax-bench`` does not: it measures compilation.
"""

from __future__ import annotations

import os
from pathlib import Path

CACHE_ENV = "AQUAJAX_COMPILATION_CACHE"
DEFAULT_CACHE = Path.home() / ".cache" / "aquajax" / "jax"


def core_count() -> int:
    """The cores this process may use (its CPU affinity)."""
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1


def use_compilation_cache() -> Path | None:
    """Turn on JAX's persistent compilation cache before the first compilation; the directory it uses.

    The directory is ``$AQUAJAX_COMPILATION_CACHE`` (``off``: no cache), else
    ``$JAX_COMPILATION_CACHE_DIR`` if set, else ``~/.cache/aquajax/jax``. Programs that compile
    in any time are kept (JAX's default keeps those over a second only): a command makes a few
    dozen small ones (its eager operations, the first chunk's set-up), about 50 ms each to compile
    and a few to load. A cached program is the one a compilation would give, so results do not
    change.
    """
    import jax

    value = os.environ.get(CACHE_ENV) or os.environ.get("JAX_COMPILATION_CACHE_DIR") or str(DEFAULT_CACHE)
    if value == "off":
        return None
    jax.config.update("jax_compilation_cache_dir", value)
    jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.0)
    return Path(value)
