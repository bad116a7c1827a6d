"""The package's commands run as the user runs them: a subprocess, quiet warnings."""

import os
import subprocess
import sys

ENV = dict(os.environ, PYTHONWARNINGS="ignore")


def run(module: str, args, cwd, timeout: int = 300) -> subprocess.CompletedProcess:
    """``python -m module *args`` in ``cwd``; its exit status and captured text output."""
    return subprocess.run([sys.executable, "-m", module, *args], cwd=cwd, env=ENV,
                          capture_output=True, text=True, timeout=timeout)


def start(module: str, args, cwd) -> subprocess.Popen:
    """``python -m module *args`` started in the background, output piped."""
    return subprocess.Popen([sys.executable, "-m", module, *args], cwd=cwd, env=ENV,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
