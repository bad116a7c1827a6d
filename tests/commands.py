"""The package's commands run as the user runs them: a subprocess, quiet warnings.

A test that calls these starts a process: mark it ``e2e`` (``make test-all``). The process inherits
the suite's environment at the time of the call (tests/conftest.py: a temporary HOME, JAX's
compilation cache in pytest's basetemp); ``cwd`` is the test's temporary directory.
"""

import os
import subprocess
import sys


def _env() -> dict:
    return dict(os.environ, PYTHONWARNINGS="ignore")


def run(module: str, args, cwd, timeout: int = 300) -> subprocess.CompletedProcess:
    """``python -m module *args`` in ``cwd``; its exit status and captured text output."""
    return subprocess.run([sys.executable, "-m", module, *args], cwd=cwd, env=_env(),
                          capture_output=True, text=True, timeout=timeout)


def start(module: str, args, cwd) -> subprocess.Popen:
    """``python -m module *args`` started in the background, output piped."""
    return subprocess.Popen([sys.executable, "-m", module, *args], cwd=cwd, env=_env(),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
