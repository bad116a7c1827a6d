"""Process set-up of the command lines: host devices and the persistent compilation cache."""

import os
import subprocess
import sys

import pytest

from aquajax import devices

SCRIPT = """
from aquajax import devices
print(devices.use_compilation_cache())
import jax, jax.numpy as jnp
print(float(jax.jit(lambda x: jnp.sin(x).sum())(jnp.arange(5.0))))
"""


def _run(env: dict) -> list[str]:
    env = dict(os.environ, JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS="0", **env)
    return subprocess.run([sys.executable, "-c", SCRIPT], env=env, capture_output=True, text=True,
                          check=True).stdout.split()


def test_compilation_cache_keeps_programs_and_a_rerun_gives_the_same_result(tmp_path):
    first = _run({devices.CACHE_ENV: str(tmp_path)})
    assert first[0] == str(tmp_path) and any(tmp_path.iterdir())
    assert _run({devices.CACHE_ENV: str(tmp_path)}) == first


def test_compilation_cache_off(tmp_path):
    assert _run({devices.CACHE_ENV: "off", "JAX_COMPILATION_CACHE_DIR": ""})[0] == "None"


@pytest.mark.parametrize("value", ["0", "two", "-1"])
def test_bad_host_device_count_is_refused(monkeypatch, value):
    monkeypatch.setenv(devices.ENV, value)
    with pytest.raises(ValueError, match=f"AQUAJAX_HOST_DEVICES='{value}' must be a whole number >= 1"):
        devices.host_device_count()
