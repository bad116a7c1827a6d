"""The submitit launcher presets: conf/hydra/launcher/slurm.yaml and local.yaml (hydra-submitit-launcher)."""

import json
import os
import warnings
from pathlib import Path

import commands
import pytest
from omegaconf import OmegaConf

from aquajax import config

pytest.importorskip("hydra_plugins.hydra_submitit_launcher")

TINY = ["train.episodes=10", "train.seeds=2", "train.chunk=10", "output.progress=false", "output.figures=false"]
NO_BASELINES = ["baselines=[]"]


def _cli(args, cwd):
    return commands.run("aquajax.commands.train", args, cwd)


def _launcher(overrides):
    """hydra.launcher as ``aquajax-train`` would compose it; any warning (e.g. Hydra's deprecated
    automatic schema matching, which a preset shadowing the plugin's schema would trigger) fails."""
    from hydra import compose, initialize_config_dir

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with initialize_config_dir(config_dir=str(config.conf_dir()), version_base="1.3"):
            cfg = compose(config_name="config", overrides=overrides, return_hydra_config=True)
    return cfg.hydra.launcher


def test_slurm_preset_extends_the_plugin_schema():
    launcher = _launcher(["hydra/launcher=slurm", "hydra.launcher.partition=mine", "hydra.sweep.dir=/shared/sweep"])
    assert launcher._target_.endswith("submitit_launcher.SlurmLauncher")
    assert OmegaConf.get_type(launcher).__name__ == "SlurmQueueConf"  # typed: a misspelt key is an error
    assert (launcher.partition, launcher.cpus_per_task, launcher.mem_gb, launcher.tasks_per_node) == ("mine", 2, 8, 1)
    assert launcher.timeout_min == 60 and launcher.array_parallelism == 16 and launcher.max_num_timeout == 0
    assert launcher.submitit_folder == "/shared/sweep/.submitit/%j"
    assert _launcher(["hydra/launcher=slurm"]).partition is None  # the user sets it
    # the plugin's own presets are not shadowed
    assert _launcher(["hydra/launcher=submitit_slurm"]).cpus_per_task is None
    assert _launcher(["hydra/launcher=submitit_local"])._target_.endswith("submitit_launcher.LocalLauncher")


def test_slurm_preset_renders_the_expected_sbatch_script(tmp_path, monkeypatch):
    """The sbatch script submitit would submit for hydra/launcher=slurm (no cluster: a dummy srun on PATH),
    built with the plugin's own mapping of hydra.launcher to executor parameters."""
    import submitit
    from hydra_plugins.hydra_submitit_launcher.config import BaseQueueConf

    (tmp_path / "srun").write_text("#!/bin/sh\nexit 0\n")
    (tmp_path / "srun").chmod(0o755)
    monkeypatch.setenv("PATH", f"{tmp_path}{os.pathsep}{os.environ.get('PATH', '')}")
    launcher = _launcher(["hydra/launcher=slurm", "hydra.launcher.partition=mine", f"hydra.sweep.dir={tmp_path}",
                          "hydra.job.name=aquajax", "+hydra.launcher.additional_parameters.mail-type=END"])
    params = OmegaConf.to_container(launcher, resolve=True)
    params.pop("_target_")
    executor = submitit.AutoExecutor(cluster="slurm", folder=params.pop("submitit_folder"),
                                     slurm_max_num_timeout=params.pop("max_num_timeout"))
    base = set(OmegaConf.structured(BaseQueueConf).keys())
    executor.update_parameters(**{k if k in base else f"slurm_{k}": v for k, v in params.items()})
    script = executor._executor._make_submission_file_text("python -m aquajax.commands.train", "uid")
    for line in ("--partition=mine", "--cpus-per-task=2", "--mem=8GB", "--ntasks-per-node=1", "--nodes=1",
                 "--time=60", "--mail-type=END", f"--output={tmp_path}/.submitit/%j/%j_0_log.out"):
        assert f"#SBATCH {line}\n" in script, line


@pytest.mark.e2e
@pytest.mark.parametrize("launcher", ["local", "submitit_local"])  # ours, and the plugin's own
def test_cli_sweep_with_the_local_submitit_launcher(tmp_path, launcher):
    proc = _cli(["-m", f"hydra/launcher={launcher}", *TINY, *NO_BASELINES, "agent.alpha=0.1,0.5",
                 f"hydra.sweep.dir={tmp_path / 'sweep'}"], cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    alphas = sorted(json.loads((tmp_path / "sweep" / job / "metrics.json").read_text())["settings"]["agent"]["alpha"]
                    for job in ("0", "1"))
    assert alphas == pytest.approx([0.1, 0.5])
    assert Path(tmp_path / "sweep" / "multirun.yaml").is_file()
    assert any((tmp_path / "sweep" / ".submitit").glob("*/*_log.out"))  # the jobs went through submitit
