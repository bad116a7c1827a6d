"""Every policy on every versioned task: ``aquajax-leaderboard``.

    aquajax-leaderboard [tasks=cage,farm_weekly] [policies=q_lambda,inverse] [out=leaderboard] [seeds=4]
                        [launcher=joblib_2cores|local|slurm [hydra.launcher.KEY=V ...]]

The tasks are ``conf/task/*.yaml`` (:mod:`aquajax.experiment.tasks`: each with a version); the
policies each learner (the tabular ones and rejax's PPO, the ``[deeprl]`` extra), its policies
inside the shield (``<learner>+shield``) and the yardsticks (:mod:`aquajax.reporting.leaderboard`).
Each (task, policy) cell is written to ``OUT/cells/<task>@<version>/<policy>.json`` and read back
on the next call with the same task version, aquajax version and settings, so adding a learner
computes only its cells; cells are independent, so separate calls (``tasks=`` and ``policies=``
each a share, on one machine or as cluster jobs writing the same ``out=``) fill one board; with
``launcher=`` the missing cells run as the jobs of a Hydra launcher (:mod:`aquajax.reporting.launch`:
joblib on one machine, SLURM through submitit). Writes ``OUT/leaderboard.json`` and
``OUT/leaderboard.md`` (per task, its policies by median MAPE) and prints the tables.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
from pathlib import Path

from aquajax.config import settings
from aquajax.experiment import tasks
from aquajax.ranges import at_least
from aquajax.reporting import launch, leaderboard

_D = leaderboard.Settings()


@dataclasses.dataclass(frozen=True)
class Settings:
    """aquajax-leaderboard's settings."""

    tasks: tuple[str, ...] | None = settings.option(None, help="the tasks (null: every one of conf/task/)",
                                                    choices=tasks.names())
    policies: tuple[str, ...] | None = settings.option(None, help="the policies (null: every one of each task)")
    out: str = settings.option("leaderboard", help="the board's directory (its cells are reused)")
    seeds: int = settings.option(_D.seeds, at_least(1), "runs each learner trains per task")
    episodes: int | None = settings.option(_D.episodes, at_least(1), "train.episodes of every tabular learner "
                                           "(null: the task's; ppo trains its own steps)")
    mpc: int = settings.option(_D.mpc_systems, at_least(1), "cages or farms MPC runs on (the first ones)")
    launcher: str | None = settings.option(None, help="compute the missing cells as jobs of this Hydra launcher "
                                           "(conf/hydra/launcher/ or a plugin's; null: in this process)")
    hydra: tuple[str, ...] = settings.option((), help="hydra.KEY=V words (+hydra.KEY=V adds one): the launcher's "
                                             "settings, e.g. hydra.launcher.partition=P; with launcher= only",
                                             key="hydra.*")


def check(chosen: Settings) -> list[tuple[tasks.Task, tuple[str, ...]]]:
    """Each chosen task, loaded, and its wanted policies; ValueError (one line) for a policy one of
    them does not have, or a launcher (or a launcher's setting) Hydra does not know."""
    loaded = [tasks.load(name) for name in chosen.tasks or tasks.names()]
    for task in loaded:
        unknown = [p for p in chosen.policies or () if p not in leaderboard.policies(task)]
        if unknown:
            raise ValueError(f"policies={','.join(unknown)}: not a policy of task {task.name}; allowed: "
                             f"{','.join(leaderboard.policies(task))}")
    if chosen.hydra and chosen.launcher is None:
        raise ValueError(f"{chosen.hydra[0]}: hydra.* settings are the launcher's; give launcher= too")
    if chosen.launcher is not None:
        launch.check(chosen.launcher, chosen.hydra)
    return [(task, tuple(chosen.policies or leaderboard.policies(task))) for task in loaded]


def _launched(board: list[tuple[tasks.Task, tuple[str, ...]]], out: Path, options: leaderboard.Settings,
              chosen: Settings) -> None:
    """Compute the missing cells of ``board`` as the launcher's jobs; ValueError if one is still missing."""
    path, n_jobs = launch.plan(board, out, options)
    if path is None:
        return  # every cell is written
    print(f"[aquajax] leaderboard: {n_jobs} jobs through hydra/launcher={chosen.launcher}; logs: {path.parent}")
    launch.run(path, n_jobs, chosen.launcher, chosen.hydra)
    missing = [f"{task.name}/{','.join(group)}" for task, wanted in board
               for group in leaderboard.jobs(task, wanted, out, options)]
    if missing:
        raise ValueError(f"the launcher's jobs left cells unwritten: {'; '.join(missing)}; logs under {path.parent}")


def run(chosen: Settings) -> Path:
    """Compute or read every cell of ``chosen``; write leaderboard.json and .md; return ``out``."""
    out = Path(chosen.out)
    wanted = check(chosen)
    options = leaderboard.Settings(chosen.seeds, chosen.episodes, chosen.mpc)
    if chosen.launcher is not None:
        _launched(wanted, out, options, chosen)
    board = {task.name: leaderboard.compute(task, policies, out, options) for task, policies in wanted}
    out.mkdir(parents=True, exist_ok=True)
    (out / "leaderboard.json").write_text(json.dumps(board, indent=2) + "\n")
    text = leaderboard.markdown(board)
    (out / "leaderboard.md").write_text(text)
    print(text)
    print(f"[aquajax] wrote {out / 'leaderboard.json'} and leaderboard.md")
    return out


def parse(argv: list[str] | None) -> Settings:
    parser = argparse.ArgumentParser(
        prog="aquajax-leaderboard", formatter_class=argparse.RawDescriptionHelpFormatter,
        description="Every policy on every versioned task (conf/task/), a cell each, reused once written.",
        epilog=settings.help_text(Settings) + "\n\nexamples:\n  aquajax-leaderboard tasks=cage,farm_weekly seeds=4"
        "\n  aquajax-leaderboard launcher=slurm hydra.launcher.partition=cpu out=/shared/leaderboard")
    parser.add_argument("settings", nargs="*", metavar="key=value", help="the settings below")
    words = parser.parse_args(argv).settings
    hydra = tuple(w for w in words if w.lstrip("+~").startswith("hydra."))  # Hydra's grammar: +key adds, ~key drops
    chosen = settings.parse(Settings, [w for w in words if w not in hydra])
    return dataclasses.replace(chosen, hydra=hydra)


def main(argv: list[str] | None = None) -> None:
    try:
        run(parse(argv))
    except ValueError as err:
        print(f"aquajax-leaderboard: error: {err}", file=sys.stderr)
        sys.exit(2)


if __name__ == "__main__":
    main()
