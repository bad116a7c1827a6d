"""Where a result came from: package and library versions, git commit, devices, host."""

from __future__ import annotations

import importlib.metadata
import os
import platform
import subprocess
from pathlib import Path

import jax
import numpy as np


def _git(*args: str) -> str | None:
    root = Path(__file__).resolve().parents[2]
    try:
        out = subprocess.run(["git", *args], cwd=root, capture_output=True, text=True, timeout=10)
    except (OSError, subprocess.SubprocessError):
        return None
    return out.stdout.strip() if out.returncode == 0 else None


def collect() -> dict:
    """A JSON-ready record of the software and machine that produced a run."""
    commit = _git("rev-parse", "HEAD")
    status = _git("status", "--porcelain", "--untracked-files=no") if commit else None
    import jaxlib

    return {
        "aquajax": importlib.metadata.version("aquajax"),
        "git_commit": commit,  # None outside a git checkout
        "git_dirty": None if status is None else bool(status),
        "python": platform.python_version(),
        "jax": jax.__version__,
        "jaxlib": jaxlib.__version__,
        "numpy": np.__version__,
        "devices": [str(d) for d in jax.devices()],
        "host_cpu_count": os.cpu_count(),
        "platform": platform.platform(),
    }
