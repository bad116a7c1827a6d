"""``aquajax-bench``: trainer throughput against a fast plain-Python loop and a C loop, in the same run.

Each case runs in its own process (so its peak memory is its own) and prints a line a person
reads on stderr (its speed and ratios, :func:`summary`) and one JSON line on stdout: system,
runs, envs, env_steps_per_s of the jitted trainer (steady state, compilation excluded),
compile_s, step_kernels (the XLA:CPU kernels of one step,
:func:`aquajax.training.profile.step_kernels`), peak_rss_mb, the Q-tables' size, and
the two baselines on the same MDP (one run, one env, float64, one core), each
with the trainer's speed ratio to it:

- ``python_env_steps_per_s`` / ``ratio_vs_python``: :mod:`benchmarks.fastloop`, the
  algorithm as a plain-Python loop written for speed;
- ``c_env_steps_per_s`` / ``ratio_vs_c``: ``benchmarks/loop.c``, the same
  algorithm in C, compiled once per invocation (``cc -O3 -march=native``, else
  ``cc -O3``) into a temporary directory; without a C compiler (or without
  ``benchmarks/loop.c``, outside an editable install) these are null and
  ``c_loop`` says why.

The loops run episodes from the first one (exploring) on, as the trainer's timed
chunks do; ``benchmarks.loop``, the readable oracle of the tests, is not timed.

    aquajax-bench                       # the default cases
    aquajax-bench --case cage_4096x1    # one case (repeatable)
    aquajax-bench --all                 # runs {1, 64, 1024, 4096, 16384} x envs {1, 64}, cage and tank
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

SYSTEMS = ("cage", "tank")
RUNS = (1, 64, 1024, 4096, 16384)
ENVS = (1, 64)
DW, DT = 10.0, 7  # the paper's grid (and its MDP read literally: mdp=literal, 6 cage / 49 tank actions)
# name: (system, runs, envs)
CASES = {f"{system}_{runs}x{envs}": (system, runs, envs) for system in SYSTEMS for runs in RUNS for envs in ENVS}
DEFAULT_CASES = ("cage_4096x1", "cage_64x64", "tank_1024x1", "cage_1024x1", "cage_16384x1")
# Episodes of each baseline loop, for about 3 s of the Python loop and 2 s of the C loop on one
# core of a 2020s x86 CPU (the default MDP: 335 steps an episode); --quick: a few, for tests.
PYTHON_EPISODES = {"cage": 9000, "tank": 6000}
C_EPISODES = {"cage": 150_000, "tank": 80_000}
QUICK_EPISODES = {"python": 3, "c": 20}
REPO = Path(__file__).resolve().parents[2]  # the checkout: benchmarks/ lies beside the package
C_SOURCE = REPO / "benchmarks" / "loop.c"
C_FLAGS = (("-O3", "-march=native"), ("-O3",))
# The trainer's timed chunks run for at least this long (seconds, after compilation and a warm-up
# chunk), and the pinned workers of a case start them together, so that their summed speed is
# that of the cores working at once and small batches are not timed on a few milliseconds.
MIN_TIMED_S = 1.5


def chunk_episodes(runs: int, envs: int) -> int:
    """Episodes per timed trainer chunk: 4, or 1 for the largest batches."""
    return 4 if runs * envs <= 16384 else 1


def _setup(system: str, dw: float, dt: int, envs: int, chunk: int):
    from aquajax import config

    return config.resolve(config.compose([
        f"system={system}", "mdp=literal", f"discretise.dw={dw}", f"discretise.dt={dt}",
        f"train.envs_per_run={envs}", f"train.chunk={chunk}", "train.episodes=100000",
        "train.stop_patience=0",
    ]))


def compile_c(directory: str | Path, source: Path = C_SOURCE) -> tuple[str | None, str]:
    """Compile ``benchmarks/loop.c`` into ``directory``: (executable or None, how / why skipped)."""
    if not source.is_file():
        return None, f"skipped: {source} not found (aquajax-bench needs an editable install for the C loop)"
    cc = shutil.which("cc")
    if cc is None:
        return None, "skipped: no C compiler (cc) found"
    binary = Path(directory) / "aquajax_loop"
    error = ""
    for flags in C_FLAGS:
        proc = subprocess.run([cc, *flags, "-o", str(binary), str(source), "-lm"], capture_output=True, text=True)
        if proc.returncode == 0 and binary.is_file():
            return str(binary), "cc " + " ".join(flags)
        error = (proc.stderr.strip().splitlines() or [f"exit status {proc.returncode}"])[-1]
    return None, f"skipped: cc failed to compile {source.name}: {error}"


def write_problem(path: str | Path, problem: dict, seed: int = 0) -> None:
    """The C loop's input: one record ``name count value ...`` per line (values round-trip exactly)."""
    if not 0 <= seed < 2**53:
        raise ValueError(f"seed={seed} must be in [0, 2^53) for the C loop")
    lines = []
    for key, value in {**problem, "seed": float(seed)}.items():
        values = value if isinstance(value, list) else [value]
        lines.append(f"{key} {len(values)} " + " ".join(repr(float(v)) for v in values))
    Path(path).write_text("\n".join(lines) + "\n")


def run_c(binary: str, problem: dict, seed: int = 0, dump: bool = False) -> dict:
    """Run the C loop on ``problem`` (:func:`benchmarks.fastloop.problem`) with the splitmix64 draws of ``seed``.

    Returns its JSON line as a dict (episodes, steps, seconds, steps_per_s, checksum); with
    ``dump``, also ``q`` (S * A floats) and ``policy_changes`` (per episode).
    """
    with tempfile.TemporaryDirectory(prefix="aquajax-loop-") as tmp:
        problem_path, dump_path = Path(tmp) / "problem.txt", Path(tmp) / "dump.txt"
        write_problem(problem_path, problem, seed)
        command = [binary, str(problem_path)] + ([str(dump_path)] if dump else [])
        proc = subprocess.run(command, capture_output=True, text=True)
        if proc.returncode != 0:
            raise RuntimeError(f"C loop failed ({proc.returncode}): {proc.stderr.strip()}")
        result = json.loads(proc.stdout.strip().splitlines()[-1])
        if dump:
            for line in dump_path.read_text().splitlines():
                name, _, *values = line.split()
                if name == "q":
                    result["q"] = [float(v) for v in values]
                elif name == "changes":
                    result["policy_changes"] = [int(v) for v in values]
    return result


def _available_mb() -> float | None:
    try:
        return os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE") / 2**20
    except (ValueError, OSError, AttributeError):
        return None


def trainer_rate(system: str, runs: int, envs: int, ready=None) -> dict:
    """The jitted trainer's steady env-steps/s on ``runs`` x ``envs`` in this process, its chunks run
    by the runner's :class:`~aquajax.training.runner.Working` batch as :func:`aquajax.training.runner.fit`
    runs them (parts over the local devices, the log brought to the host); with compile_s and parts.

    Chunks are timed for at least :data:`MIN_TIMED_S` after a warm-up chunk; ``ready()``, if
    given, is called between the two (it returns when the timing may start)."""
    import jax
    import numpy as np

    from aquajax.sim import env
    from aquajax.training import profile, runner, train

    chunk = chunk_episodes(runs, envs)
    setup = _setup(system, DW, DT, envs, chunk)
    static = setup.static._replace(record_policy_changes=False)
    init, run_chunk, _ = train.make_train(static)
    params = env.repeated(setup.params, runs)
    keys = jax.random.split(jax.random.PRNGKey(0), runs)
    working = runner.Working(jax.jit(init)(keys, params), params, np.arange(runs), jax.local_devices())  # fit's parts
    chunk_fn = jax.jit(run_chunk, donate_argnums=0)
    t0 = time.perf_counter()
    kernels = profile.step_kernels(chunk_fn.lower(working.parts[0], working.params[0]).compile().as_text())["total"]
    compile_s = time.perf_counter() - t0

    def chunk_all():
        working.run(chunk_fn)  # every part at once, its log on the host, as runner.fit trains a chunk
        jax.block_until_ready(working.parts)

    chunk_all()  # warm-up
    if ready is not None:
        ready()
    repeats, t0 = 0, time.perf_counter()
    while repeats < 2 or time.perf_counter() - t0 < MIN_TIMED_S:
        chunk_all()
        repeats += 1
    seconds = time.perf_counter() - t0
    steps = repeats * chunk * static.max_steps * runs * envs  # the padding's steps are not counted
    return {"env_steps_per_s": steps / seconds, "compile_s": compile_s, "parts": len(working.parts),
            "step_kernels": kernels, "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}


def _pinned_rate(system: str, runs: int, envs: int) -> dict:
    """:func:`trainer_rate` in a pinned process, timed once every process of its pool is warm."""
    from aquajax.training import runner

    return trainer_rate(system, runs, envs, ready=runner.together)


def _pinned_rates(system: str, runs: int, envs: int, n_workers: int) -> list[dict]:
    """:func:`trainer_rate` of each share of the runs, measured at once in one process per core,
    each pinned to its core (:func:`aquajax.training.runner.pinned`, as the commands train)."""
    from aquajax.training import runner

    with runner.pinned(n_workers) as (pool, _):
        jobs = [pool.submit(_pinned_rate, system, len(share), envs) for share in runner.shares(runs, n_workers)]
        return [job.result() for job in jobs]


def _fastloop():
    """``benchmarks/fastloop.py`` of the checkout (the bench's plain-Python baseline lives outside the package)."""
    if not (REPO / "benchmarks" / "fastloop.py").is_file():
        raise SystemExit(f"aquajax-bench: no benchmarks/fastloop.py beside the package at {REPO}; "
                         "run it from a checkout (pip install -e .)")
    if str(REPO) not in sys.path:
        sys.path.insert(0, str(REPO))
    from benchmarks import fastloop

    return fastloop


def run_case(name: str, c_binary: str | None, c_note: str, quick: bool = False) -> dict:
    import jax

    from aquajax.training import runner

    fastloop = _fastloop()

    system, runs, envs = CASES[name]
    chunk = chunk_episodes(runs, envs)
    setup = _setup(system, DW, DT, envs, chunk)
    static = setup.static._replace(record_policy_changes=False)
    table_mb = runs * static.grid.n_states * static.env.n_actions * 4 / 2**20
    budget_mb = (2 + (envs > 1)) * table_mb + 500  # tables in and out (and the duplicate counts)
    n_workers = runner.process_count(runs)
    out = {
        "case": name, "system": system, "runs": runs, "envs": envs, "dw": DW, "dt": DT,
        "states": static.grid.n_states, "actions": static.env.n_actions, "episodes_per_chunk": chunk,
        "q_tables_mb": round(table_mb, 1), "memory_budget_mb": round(budget_mb),
        "device": jax.devices()[0].platform, "devices": len(jax.local_devices()),
        "parts": len(runner.part_devices(runs, jax.local_devices())), "workers": n_workers,
    }
    available = _available_mb()
    if out["device"] == "cpu" and available is not None and budget_mb > 0.8 * available:
        return {**out, "skipped": f"needs about {budget_mb:.0f} MB, {available:.0f} MB available"}

    one = trainer_rate(system, runs, envs)  # one process (on a CPU: one core, one device)
    rate, compile_s, peak_mb = one["env_steps_per_s"], one["compile_s"], one["peak_rss_mb"]
    if n_workers > 1:  # as the commands train on a CPU: one pinned process per core
        pinned = _pinned_rates(system, runs, envs, n_workers)
        rate = sum(p["env_steps_per_s"] for p in pinned)
        compile_s = max(p["compile_s"] for p in pinned)
        peak_mb = sum(p["peak_rss_mb"] for p in pinned)

    # The baselines: one run, one env, the same MDP, float64.
    single = setup.static._replace(n_envs=1)
    py_episodes = QUICK_EPISODES["python"] if quick else PYTHON_EPISODES[system]
    t0 = time.perf_counter()
    result = fastloop.run(single, setup.params, episodes=py_episodes)
    py_rate = result.steps / (time.perf_counter() - t0)
    c_rate = c_episodes = None
    if c_binary is not None:
        c_episodes = QUICK_EPISODES["c"] if quick else C_EPISODES[system]
        c_rate = run_c(c_binary, fastloop.problem(single, setup.params, c_episodes))["steps_per_s"]
    return {
        **out,
        "env_steps_per_s": round(rate), "one_process_env_steps_per_s": round(one["env_steps_per_s"]),
        "compile_s": round(compile_s, 2), "step_kernels": one["step_kernels"], "peak_rss_mb": round(peak_mb),
        "python_loop_episodes": py_episodes, "python_env_steps_per_s": round(py_rate),
        "ratio_vs_python": float(f"{rate / py_rate:.3g}"),
        "c_loop": c_note, "c_loop_episodes": c_episodes,
        "c_env_steps_per_s": None if c_rate is None else round(c_rate),
        "ratio_vs_c": None if c_rate is None else float(f"{rate / c_rate:.3g}"),
    }


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(prog="aquajax-bench", description=__doc__.splitlines()[0])
    parser.add_argument("--case", action="append", choices=sorted(CASES), metavar="CASE",
                        help=f"case SYSTEM_RUNSxENVS: SYSTEM in {SYSTEMS}, RUNS in {RUNS}, ENVS in {ENVS} "
                             f"(repeatable; default: {', '.join(DEFAULT_CASES)})")
    parser.add_argument("--all", action="store_true", help="run every case")
    parser.add_argument("--inline", action="store_true", help=argparse.SUPPRESS)  # run in this process
    parser.add_argument("--quick", action="store_true", help=argparse.SUPPRESS)  # a few loop episodes (tests)
    parser.add_argument("--c-binary", help=argparse.SUPPRESS)  # the C loop compiled by the parent
    parser.add_argument("--c-note", help=argparse.SUPPRESS)  # how it was compiled, or why skipped
    args = parser.parse_args(argv)
    names = list(CASES) if args.all else (args.case or list(DEFAULT_CASES))
    with tempfile.TemporaryDirectory(prefix="aquajax-bench-") as tmp:
        if args.c_note is not None:
            binary, note = args.c_binary, args.c_note
        else:
            binary, note = compile_c(tmp)
        if args.inline:
            for name in names:
                print(json.dumps(run_case(name, binary, note, args.quick)), flush=True)
            return
        for name in names:
            command = [sys.executable, "-m", "aquajax.commands.bench", "--inline", "--case", name, "--c-note", note]
            command += (["--c-binary", binary] if binary else []) + (["--quick"] if args.quick else [])
            proc = subprocess.run(command, capture_output=True, text=True)
            if proc.returncode != 0:
                error = proc.stderr.strip().splitlines()[-1:] or [f"exit status {proc.returncode}"]
                print(json.dumps({"case": name, "error": error}), flush=True)
            else:
                line = proc.stdout.strip().splitlines()[-1]
                print(line, flush=True)
                print(summary(json.loads(line)), file=sys.stderr, flush=True)


def summary(row: dict) -> str:
    """One line a person reads: a case's speed and its ratios to the loops of the same run (stderr;
    the JSON line on stdout carries every field)."""
    if "skipped" in row:
        return f"[aquajax-bench] {row['case']}: skipped ({row['skipped']})"
    c = f", {row['ratio_vs_c']:.2f}x the C loop" if row.get("ratio_vs_c") else f" (no C loop: {row.get('c_loop')})"
    return (f"[aquajax-bench] {row['case']}: {row['env_steps_per_s']:.3g} env-steps/s{c}, "
            f"{row['ratio_vs_python']:.1f}x the fast Python loop; {row['step_kernels']} kernels a step, "
            f"compiled in {row['compile_s']:.1f} s")


if __name__ == "__main__":
    main()
