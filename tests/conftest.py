"""Shared set-up of the suite: two host devices, and no test writes outside a temporary directory.

Two tiers (markers in pyproject.toml):

- ``make test``: ``-m "not e2e and not slow"``, in-process tests on small shapes (under 5 minutes on 2 cores).
- ``make test-all``: everything, also ``e2e`` (a test that starts a process: the command lines as the
  user runs them, kill and resume, the launchers, the notebooks, the study's and bench's pinned
  workers) and ``slow`` (long in process: a science check, or one that compiles for 10 s or more,
  such as the solver baselines on a trained run).

Isolation, for every test and every process a test starts (they inherit the environment):

- ``HOME`` and the XDG directories point into a temporary directory made when this file is imported,
  before any test module imports matplotlib, Jupyter or JAX (their caches and config go there), and
  removed when the session ends; so the suite neither reads nor writes the user's home.
- JAX's persistent compilation cache, which ``aquajax-train`` and ``aquajax-study`` turn on
  (``aquajax.training.devices.use_compilation_cache``), goes to ``<pytest basetemp>/jax-cache``.
- A test of the fast tier trains in its own process (``AQUAJAX_WORKERS=1``).
- Every test runs with its ``tmp_path`` as the working directory, so a Hydra run without
  ``hydra.run.dir`` writes ``outputs/`` or ``multirun/`` there, and the session fails if one
  appeared in the repository anyway.
"""

import os
import shutil
import tempfile
from pathlib import Path

import pytest

# Two host devices: every in-process runner.fit of the suite splits its runs over both, as on a machine with
# two accelerators (the device split's path; on a CPU the commands train in pinned processes of one device each).
os.environ.setdefault("XLA_FLAGS", "--xla_force_host_platform_device_count=2")

REPO = Path(__file__).resolve().parent.parent
WATCHED = ("outputs", "multirun", "results")  # what a run writes relative to its working directory

_HOME = Path(tempfile.mkdtemp(prefix="aquajax-tests-home-"))
for _name, _sub in (("HOME", ""), ("XDG_CACHE_HOME", ".cache"), ("XDG_CONFIG_HOME", ".config"),
                    ("XDG_DATA_HOME", ".local/share"), ("MPLCONFIGDIR", ".config/matplotlib"),
                    ("IPYTHONDIR", ".ipython")):
    os.environ[_name] = str(_HOME / _sub)
os.environ.pop("JAX_COMPILATION_CACHE_DIR", None)  # the user's cache is not this suite's
_BEFORE = {name for name in WATCHED if (REPO / name).exists()}


@pytest.fixture(scope="session", autouse=True)
def _compilation_cache(tmp_path_factory):
    """JAX's persistent compilation cache of every command a test runs, in the session's basetemp."""
    from aquajax.training import devices

    cache = tmp_path_factory.getbasetemp() / "jax-cache"
    os.environ[devices.CACHE_ENV] = str(cache)
    yield cache
    os.environ.pop(devices.CACHE_ENV, None)


@pytest.fixture(autouse=True)
def _in_tmp_path(request, tmp_path, monkeypatch):
    """Each test runs in its own temporary directory; one not marked e2e trains in this process
    (``$AQUAJAX_WORKERS=1``, aquajax.training.runner) unless it asks for pinned processes itself."""
    monkeypatch.chdir(tmp_path)
    if request.node.get_closest_marker("e2e") is None:
        monkeypatch.setenv("AQUAJAX_WORKERS", "1")


def pytest_sessionfinish(session, exitstatus):
    written = sorted(name for name in WATCHED if (REPO / name).exists() and name not in _BEFORE)
    if written:
        print(f"\nconftest: the tests wrote {', '.join(written)} into the repository {REPO}")
        session.exitstatus = pytest.ExitCode.TESTS_FAILED


def pytest_unconfigure(config):
    shutil.rmtree(_HOME, ignore_errors=True)
