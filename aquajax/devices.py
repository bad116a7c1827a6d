"""One JAX device per CPU core, so that :func:`aquajax.train.fit` trains on every core.

XLA runs one computation on one core; :func:`aquajax.train.fit` splits a batch's runs over
all local devices and runs them at once. On a CPU the command lines therefore ask XLA, before
JAX starts, for as many host devices as the machine has cores
(``--xla_force_host_platform_device_count``). A GPU or TPU, when present, is used as it is.

Override with ``AQUAJAX_HOST_DEVICES=N`` (e.g. 1 to use one core), or by setting the XLA flag
in ``XLA_FLAGS`` yourself.
"""

from __future__ import annotations

import os

FLAG = "--xla_force_host_platform_device_count"
ENV = "AQUAJAX_HOST_DEVICES"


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
