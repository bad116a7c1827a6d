"""The leaderboard's cells as the jobs of a Hydra launcher: ``aquajax-leaderboard launcher=<preset>``.

The board's missing cells are grouped into independent jobs (:func:`aquajax.reporting.leaderboard.jobs`:
a learner's cells, trained once; a task's yardsticks) and written to a plan,
``OUT/jobs/<time>_<id>/plan.json``. The plan is then run as a Hydra multirun of this module's app, one
job per entry (``job=0,1,...``), through the launcher chosen: the same presets as
``aquajax-train -m`` sweeps (``conf/hydra/launcher/``: ``joblib_2cores``, ``local``, ``slurm``, or the
plugins' ``basic``, ``joblib``, ``submitit_local``, ``submitit_slurm``), with ``hydra.*`` overrides
(``hydra.launcher.partition=gpu``). Each job computes its cells and writes them under ``OUT/cells/``,
exactly as a call without a launcher would; the call waits for every job, then reads the board back.
On a cluster, ``OUT`` (the plan, the cells, the jobs' logs) must be on a filesystem the nodes share.
One job by hand, in this process: ``python -m aquajax.reporting.launch plan=PLAN job=3``.
"""

from __future__ import annotations

import dataclasses
import json
import logging
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from omegaconf import MISSING

from aquajax.config import setups
from aquajax.experiment import tasks
from aquajax.reporting import leaderboard

APP = "leaderboard_job"  # the app's primary config, in Hydra's ConfigStore


@dataclasses.dataclass
class JobConfig:
    plan: str = MISSING  # the plan's path
    job: int = MISSING  # the entry of the plan this job computes


def launchers() -> tuple[str, ...]:
    """Every ``hydra/launcher`` choice: the project's presets and the installed plugins'."""
    from hydra.core.config_store import ConfigStore
    from hydra.core.plugins import Plugins

    Plugins.instance()  # registers the plugins' launcher configs
    plugins = {Path(name).stem for name in ConfigStore.instance().repo["hydra"]["launcher"]}
    return tuple(sorted(plugins | {p.stem for p in (setups.conf_dir() / "hydra" / "launcher").glob("*.yaml")}))


def _register() -> None:
    from hydra.core.config_store import ConfigStore

    ConfigStore.instance().store(name=APP, node=JobConfig)


def _arguments(plan: Path, n_jobs: int, launcher: str, overrides: tuple[str, ...]) -> list[str]:
    """The multirun's overrides: the launcher, its settings, the plan's jobs, the sweep directory."""
    return [f"hydra/launcher={launcher}", *overrides, f"plan={plan}", f"job={','.join(map(str, range(n_jobs)))}",
            f"hydra.sweep.dir={plan.parent}", f"hydra.job.name={APP}"]


def check(launcher: str, overrides: tuple[str, ...]) -> None:
    """ValueError (one line) for an unknown launcher or an override Hydra refuses, before any job."""
    from hydra import compose, initialize_config_dir
    from hydra.errors import HydraException

    allowed = launchers()
    if launcher not in allowed:
        raise ValueError(f"launcher={launcher!r} is unknown; allowed: {list(allowed)}")
    _register()
    try:
        with initialize_config_dir(config_dir=str(setups.conf_dir()), version_base="1.3"):
            compose(config_name=APP, overrides=_arguments(Path("plan.json"), 1, launcher, overrides),
                    return_hydra_config=True)
    except HydraException as err:
        raise ValueError(f"launcher={launcher} {' '.join(overrides)}: {str(err).splitlines()[0]}") from None


def plan(board: list[tuple[tasks.Task, tuple[str, ...]]], out: Path, settings: leaderboard.Settings
         ) -> tuple[Path | None, int]:
    """Write the plan of every job the cells of ``board`` ((task, wanted policies) pairs) still need,
    under ``OUT/jobs/<time>_<id>/``; (its path, the number of jobs), (None, 0) if none is needed."""
    entries = [{"task": task._asdict(), "policies": list(group)}
               for task, wanted in board for group in leaderboard.jobs(task, wanted, out, settings)]
    if not entries:
        return None, 0
    out = Path(out).resolve()
    (out / "jobs").mkdir(parents=True, exist_ok=True)
    path = Path(tempfile.mkdtemp(prefix=time.strftime("%Y-%m-%d_%H-%M-%S_"), dir=out / "jobs")) / "plan.json"
    path.write_text(json.dumps({"out": str(out), "settings": settings._asdict(),
                                "jobs": entries}, indent=2) + "\n")
    return path, len(entries)


def run_job(path: Path, job: int) -> None:
    """Compute and write the cells of the plan's entry ``job``."""
    logging.getLogger("jax").setLevel(logging.WARNING)  # a job logs at INFO: not jax's backend notices
    written = json.loads(Path(path).read_text())
    entry = written["jobs"][job]
    task = tasks.Task(**{**entry["task"], "train": tuple(entry["task"]["train"])})
    leaderboard.compute(task, tuple(entry["policies"]), Path(written["out"]),
                        leaderboard.Settings(**written["settings"]))


def run(path: Path, n_jobs: int, launcher: str, overrides: tuple[str, ...]) -> None:
    """Run the plan's ``n_jobs`` jobs through ``launcher`` and wait for them; ValueError (one line)
    if any failed (the cells the others wrote are kept)."""
    app = f"from {__name__} import main; main()"  # (not -m: the jobs' function is pickled by its module's name)
    command = [sys.executable, "-c", app, "-m", *_arguments(path, n_jobs, launcher, overrides)]
    done = subprocess.run(command, check=False)
    if done.returncode:
        raise ValueError(f"the launcher's jobs failed (exit {done.returncode}); their logs are under {path.parent}; "
                         f"the cells written are kept, and the next call computes only the rest")


def _app(cfg) -> None:
    run_job(Path(cfg.plan), int(cfg.job))


def main() -> None:
    import hydra

    _register()
    hydra.main(version_base="1.3", config_path=str(setups.conf_dir()), config_name=APP)(_app)()


if __name__ == "__main__":
    main()
