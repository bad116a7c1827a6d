"""Process set-up of the command lines: the cores they train on and the persistent compilation cache."""

import os
import subprocess
import sys
from pathlib import Path

import pytest

from aquajax.training import devices

SCRIPT = """
from aquajax.training import devices
print(devices.use_compilation_cache())
import jax, jax.numpy as jnp
print(float(jax.jit(lambda x: jnp.sin(x).sum())(jnp.arange(5.0))))
"""


def _run(env: dict) -> list[str]:
    env = dict(os.environ, JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS="0", **env)
    return subprocess.run([sys.executable, "-c", SCRIPT], env=env, capture_output=True, text=True,
                          check=True).stdout.split()


@pytest.mark.e2e
def test_compilation_cache_keeps_programs_and_a_rerun_gives_the_same_result(tmp_path):
    first = _run({devices.CACHE_ENV: str(tmp_path)})
    assert first[0] == str(tmp_path) and any(tmp_path.iterdir())
    assert _run({devices.CACHE_ENV: str(tmp_path)}) == first


@pytest.mark.e2e
def test_compilation_cache_off(tmp_path):
    assert _run({devices.CACHE_ENV: "off", "JAX_COMPILATION_CACHE_DIR": ""})[0] == "None"


def test_compilation_cache_directory_follows_the_environment(tmp_path, monkeypatch):
    """In process: the directory use_compilation_cache gives JAX, by the order of the variables."""
    import jax

    before = jax.config.jax_compilation_cache_dir
    try:
        monkeypatch.setenv("JAX_COMPILATION_CACHE_DIR", str(tmp_path / "jax"))
        monkeypatch.setenv(devices.CACHE_ENV, str(tmp_path / "aquajax"))
        assert devices.use_compilation_cache() == tmp_path / "aquajax"
        assert jax.config.jax_compilation_cache_dir == str(tmp_path / "aquajax")
        monkeypatch.delenv(devices.CACHE_ENV)
        assert devices.use_compilation_cache() == tmp_path / "jax"
        monkeypatch.delenv("JAX_COMPILATION_CACHE_DIR")
        assert devices.use_compilation_cache() == devices.DEFAULT_CACHE
        monkeypatch.setenv(devices.CACHE_ENV, "off")
        jax.config.update("jax_compilation_cache_dir", before)
        assert devices.use_compilation_cache() is None
        assert jax.config.jax_compilation_cache_dir == before
    finally:
        jax.config.update("jax_compilation_cache_dir", before)


def test_the_suite_keeps_the_cache_and_home_in_temporary_directories(tmp_path_factory):
    """tests/conftest.py: a command a test runs caches its programs in pytest's basetemp, and the
    default cache lies in the suite's temporary HOME, not the user's."""
    cache = Path(os.environ[devices.CACHE_ENV])
    assert cache.is_relative_to(tmp_path_factory.getbasetemp())
    assert devices.DEFAULT_CACHE.is_relative_to(Path(os.environ["HOME"]))
    assert Path(os.environ["HOME"]).name.startswith("aquajax-tests-home-")


def test_the_commands_train_on_the_cores_this_process_may_use():
    assert devices.core_count() == len(os.sched_getaffinity(0))
