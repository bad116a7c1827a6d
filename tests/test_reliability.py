"""Runs that resume after a kill, stop cleanly on SIGTERM, never mix, and say where they came from."""

import json
import signal
import time

import commands
import numpy as np
import pytest

from aquajax.training import checkpoint

RUN = ["train.episodes=1500", "train.seeds=2", "train.chunk=100", "baselines=[]", "output.figures=false",
       "output.progress=false"]
QUICK = ["train.episodes=20", "train.seeds=2", "train.chunk=10", "baselines=[]", "output.figures=false",
         "output.progress=false"]


def checkpoint_files(path):
    """The checkpoint files a run with ``checkpoint=path`` has written so far: ``path``, or its
    pinned processes' shares (:func:`aquajax.training.runner.share_checkpoint`)."""
    return [path] if path.is_file() else sorted(path.parent.glob(f"{path.stem}.share*of*{path.suffix}"))


def _cli(args, cwd):
    return commands.run("aquajax.commands.train", args, cwd)


def _start(args, cwd):
    return commands.start("aquajax.commands.train", args, cwd)


def _wait_for_checkpoint(run, proc, timeout=120):
    """The checkpoint files of ``run`` (one per pinned process that trains it), once one exists."""
    t0 = time.time()
    while not (found := checkpoint_files(run / checkpoint.FILENAME)):
        assert proc.poll() is None, proc.communicate()
        assert time.time() - t0 < timeout
        time.sleep(0.05)
    return found


def _tables(run):
    with np.load(run / "q_tables.npz") as data:
        return {k: data[k] for k in data.files}


@pytest.mark.e2e
def test_killed_run_resumes_to_the_uninterrupted_result(tmp_path):
    whole = tmp_path / "whole"
    assert _cli(RUN + [f"hydra.run.dir={whole}"], tmp_path).returncode == 0
    killed = tmp_path / "killed"
    proc = _start(RUN + [f"hydra.run.dir={killed}"], tmp_path)
    first = _wait_for_checkpoint(killed, proc)[0]
    proc.send_signal(signal.SIGKILL)
    proc.communicate()
    assert not (killed / "metrics.json").exists()
    _, meta = checkpoint.load(first)
    assert meta["fingerprint"]
    time.sleep(1)  # the pinned processes die with the command: no checkpoint changes after it
    stamps = {p: p.stat().st_mtime_ns for p in checkpoint_files(killed / checkpoint.FILENAME)}
    time.sleep(2)
    assert {p: p.stat().st_mtime_ns for p in checkpoint_files(killed / checkpoint.FILENAME)} == stamps
    resumed = _cli(RUN + [f"hydra.run.dir={killed}", "resume=true"], tmp_path)
    assert resumed.returncode == 0, resumed.stderr
    assert "resuming from" in (killed / "cli.log").read_text()
    a, b = _tables(whole), _tables(killed)
    for name in a:
        np.testing.assert_array_equal(a[name], b[name], err_msg=name)
    ma, mb = (json.loads((d / "metrics.json").read_text()) for d in (whole, killed))
    assert ma["mape"] == mb["mape"] and ma["episodes"] == mb["episodes"]
    assert not checkpoint_files(killed / checkpoint.FILENAME)  # removed once training is complete
    again = _cli(RUN + [f"hydra.run.dir={killed}", "resume=true"], tmp_path)
    assert again.returncode == 0 and "nothing to do" in again.stdout


@pytest.mark.e2e
def test_sigterm_writes_a_checkpoint_and_says_how_to_resume(tmp_path):
    out = tmp_path / "run"
    proc = _start(RUN + ["train.episodes=30000", f"hydra.run.dir={out}"], tmp_path)
    _wait_for_checkpoint(out, proc)
    proc.send_signal(signal.SIGTERM)
    _, stderr = proc.communicate(timeout=120)
    assert proc.returncode == 128 + signal.SIGTERM
    lines = [line for line in stderr.strip().splitlines() if line]
    assert len(lines) == 1 and "Traceback" not in stderr, stderr
    assert "stopped by SIGTERM" in lines[0] and "resume=true" in lines[0] and f"hydra.run.dir={out}" in lines[0]
    for path in checkpoint_files(out / checkpoint.FILENAME):
        leaves, _ = checkpoint.load(path)
        assert 0 < int(leaves["chunks_done"]) < 300


@pytest.mark.e2e
def test_results_of_another_configuration_are_refused_then_overwritten(tmp_path):
    out = tmp_path / "run"
    grid = "+grid={agent.alpha: [0.1, 0.5]}"
    assert _cli(QUICK + [grid, f"hydra.run.dir={out}"], tmp_path).returncode == 0
    assert (out / "point_001" / "metrics.json").is_file()
    refused = _cli(QUICK + [f"hydra.run.dir={out}"], tmp_path)  # another configuration: no grid
    assert refused.returncode == 2
    assert "holds results of another configuration" in refused.stderr
    assert (out / "point_001" / "metrics.json").is_file()  # nothing was touched
    assert _cli(QUICK + [f"hydra.run.dir={out}", "overwrite=true"], tmp_path).returncode == 0
    assert not (out / "point_000").exists() and (out / "metrics.json").is_file()  # no stale points
    assert _cli(QUICK + [f"hydra.run.dir={out}"], tmp_path).returncode == 0  # same configuration: rerun


@pytest.mark.e2e
def test_a_resumed_sweep_completes_only_the_unfinished_jobs(tmp_path):
    sweep = tmp_path / "sweep"
    args = ["-m", *QUICK, "agent.alpha=0.1,0.5", f"hydra.sweep.dir={sweep}"]
    assert _cli(args, tmp_path).returncode == 0
    done = (sweep / "0" / "metrics.json").stat().st_mtime_ns
    record = json.loads((sweep / "1" / "run.json").read_text())
    (sweep / "1" / "run.json").write_text(json.dumps(dict(record, status="running")))  # as if killed
    (sweep / "1" / "metrics.json").unlink()
    proc = _cli(args + ["resume=true"], tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert (sweep / "0" / "metrics.json").stat().st_mtime_ns == done
    assert (sweep / "1" / "metrics.json").is_file()


@pytest.mark.e2e
def test_provenance_and_the_log_file(tmp_path):
    out = tmp_path / "run"
    proc = _cli(QUICK + ["agent.alpha=0.1", f"hydra.run.dir={out}"], tmp_path)
    assert proc.returncode == 0, proc.stderr
    settings = json.loads((out / "metrics.json").read_text())["settings"]
    p = settings["provenance"]
    for field in ("aquajax", "git_commit", "git_dirty", "python", "jax", "jaxlib", "numpy", "devices",
                  "host_cpu_count"):
        assert field in p, field
    assert p["devices"] and p["host_cpu_count"] >= 1
    assert settings["config"]["agent"]["alpha"] == 0.1 and settings["agent"]["alpha"] == 0.1  # no float32 noise
    log = (out / "cli.log").read_text()
    assert "MAPE" in log and "outputs in" in log


def test_a_checkpoint_of_other_shapes_is_refused(tmp_path):
    path = tmp_path / checkpoint.FILENAME
    checkpoint.save(path, {"state.q": np.zeros(6)}, {"fingerprint": "abc"})
    with pytest.raises(ValueError, match="another configuration"):
        checkpoint.check_compatible(checkpoint.load(path)[1], "xyz", {"state.q": [6]}, path)
    with pytest.raises(ValueError, match=r"state.q of shape \[6\], this run needs \[8\]"):
        checkpoint.check_compatible(checkpoint.load(path)[1], "abc", {"state.q": [8]}, path)
    assert not (tmp_path / (checkpoint.FILENAME + ".tmp")).exists()
