"""One JAX device per CPU core, so that :func:`aquajax.train.fit` trains on every core.

XLA runs one computation on one core; :func:`aquajax.train.fit` splits a batch's runs over
all local devices and runs them at once. On a CPU the command lines therefore ask XLA, before
JAX starts, for as many host devices as the machine has cores
(``--xla_force_host_platform_device_count``). A GPU or TPU, when present, is used as it is.

Override with ``AQUAJAX_HOST_DEVICES=N`` (e.g. 1 to use one core), or by setting the XLA flag
in ``XLA_FLAGS`` yourself.

``aquajax-train`` and ``aquajax-study`` also keep JAX's persistent compilation cache
(:func:`use_compilation_cache`), so a rerun loads the compiled programs instead of compiling
them again. ``aquajax-bench`` does not: it measures compilation.
"""

from __future__ import annotations

import os
from pathlib import Path

FLAG = "--xla_force_host_platform_device_count"
ENV = "AQUAJAX_HOST_DEVICES"
CACHE_ENV = "AQUAJAX_COMPILATION_CACHE"
DEFAULT_CACHE = Path.home() / ".cache" / "aquajax" / "jax"


def host_device_count() -> int:
    """Devices to make on a CPU: ``$AQUAJAX_HOST_DEVICES`` if set, else the cores this process may use."""
    value = os.environ.get(ENV)
    if value is None:
        return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1
    if not value.isdigit() or int(value) < 1:
        raise ValueError(f"{ENV}={value!r} must be a whole number >= 1")
    return int(value)


def use_all_cores() -> None:
    """Add the host-device flag to ``XLA_FLAGS`` (unless already there); call before JAX starts."""
    flags = os.environ.get("XLA_FLAGS", "")
    if FLAG not in flags:
        os.environ["XLA_FLAGS"] = f"{flags} {FLAG}={host_device_count()}".strip()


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
