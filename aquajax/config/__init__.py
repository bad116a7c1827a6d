"""Configuration: Hydra's YAML (``conf/``) composed, checked and frozen once, outside jit.

``schema`` is the structured config (every key, type, range and default); ``setups`` turns a
composed config into a typed :class:`Setup` (the trainer's static and per-run params, the
baselines' options); ``settings`` reads the run-directory commands' ``key=value`` settings.
The public names of ``setups`` are re-exported here: ``from aquajax import config;
config.resolve(config.compose([...]))``.
"""

from aquajax.config.setups import (
    GRID_KEYS,
    TABULAR_ONLY,
    Setup,
    apply_point,
    batch,
    check_command_line,
    check_overrides,
    check_warm_start,
    compose,
    conf_dir,
    describe,
    fingerprint,
    grid_points,
    groups,
    input_path,
    load_reference,
    names,
    parse_overrides,
    resolve,
    scenario,
    sweep_jobs,
    training_systems,
    warm_tables,
)

__all__ = [
    "GRID_KEYS", "TABULAR_ONLY", "Setup", "apply_point", "batch", "check_command_line", "check_overrides",
    "check_warm_start", "compose", "conf_dir", "describe", "fingerprint", "grid_points", "groups", "input_path",
    "load_reference", "names", "parse_overrides", "resolve", "scenario", "sweep_jobs", "training_systems",
    "warm_tables",
]
