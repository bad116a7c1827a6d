"""Resolve a Hydra/OmegaConf configuration, once and outside jit, into typed settings.

The configuration's keys, types and ranges are :mod:`aquajax.config.schema`'s. :func:`compose`
composes it as ``aquajax-train`` would (its overrides checked first, :func:`check_overrides`);
:func:`resolve` checks every value (one-line ``ValueError`` naming the key as the user types
it), then what needs the model (water within the growth preset's domain, the tank's
temperatures, the episode length), and returns a :class:`Setup`: the reference trajectory, the
static trainer settings and the numeric parameters of one run. :func:`batch` expands a setup
over its hyperparameter grid and seeds into the leading run axis the trainer maps over.
:func:`sweep_jobs` expands a Hydra sweep into its jobs as ``aquajax-train -m`` would. No
DictConfig enters jit.
"""

from __future__ import annotations

import itertools
import logging
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from aquajax.baselines import control, farm, suite
from aquajax.config import calibration, schema
from aquajax.config import deep as deep_settings
from aquajax.sim import env, forcing, growth, reference, rewards
from aquajax.tabular import discretise, policy
from aquajax.training import train

# Warnings of resolve() (values accepted under system.allow_out_of_range, a tank's ignored forcing
# temperature, a reference above discretise.w_max): one line each, on the "aquajax.config" logger.
log = logging.getLogger("aquajax.config")  # the settings warnings, whichever module of config/ warns

# Grid keys that are numeric pytree leaves (one compilation for the whole grid): key -> (group, field)
# of train.TrainParams, the schema's fields marked grid= (reward.kind's values are reward names), and
# "growth.<field>" for every growth model's coefficient, e.g. growth.rho (disturbed coefficients).
GRID_KEYS = schema.grid_keys()
# The learner.* settings that are numeric per-run leaves (of AgentParams.learner), e.g. trace_decay.
LEARNER_LEAVES = tuple(key[len("learner."):] for key in GRID_KEYS if key.startswith("learner."))


class Setup(NamedTuple):
    experiment: str | None  # name of the experiment config, if any
    mdp: str | None  # name of the MDP preset, if known
    reward: str  # reward name of the configuration (a grid may vary it)
    reference: reference.Reference
    static: train.TrainStatic
    params: train.TrainParams  # one run, scalar leaves
    grid: dict[str, list[float]]  # GRID_KEYS name -> values (cartesian product)
    seeds: int
    seed: int
    harvest_at_last_bins: bool = False  # evaluation: harvest on reaching the last time and weight bin
    unvisited: str = "argmax"  # evaluation: what a table deploys where training never went (policy.RULES)
    baselines: suite.Options = suite.Options()  # baselines evaluated after training, and their settings
    stocking: int = 1000  # fish per cage or tank (system.stocking), a whole number >= 1
    train_disturbance: Any = None  # disturbance.Scenario each env of a run draws its cage from, or None
    train_disturbance_seed: int = 0  # seed of those draws (seed i of the batch: fold_in(key, i))
    learner: str = "q_learning"  # the learner's name (learner.name: aquajax.learners.NAMES or .DEEP)
    q_init_from: str = "none"  # agent.q_init_from: the tables training starts from (suite.WARM_STARTS)
    deep: dict | None = None  # a deep learner's learner.* settings (aquajax.experiment.deeprun), None for a table's


def conf_dir() -> Path:
    """The project's ``conf/`` directory (next to the package in an editable install)."""
    path = Path(__file__).resolve().parents[2] / "conf"
    if not (path / "config.yaml").is_file():
        raise RuntimeError(f"aquajax configuration not found at {path}; install with 'pip install -e .'")
    return path


def names() -> dict[str, tuple[str, ...]]:
    """The names the schema's keys may take, from the modules that own them (:mod:`aquajax.config.schema`)."""
    from aquajax import learners  # the learners' registry (its modules build on the trainer's pieces)

    return {"system": env.SYSTEMS, "integrator": growth.INTEGRATORS, "reward": rewards.REWARDS,
            "timing": rewards.TIMINGS, "growth_preset": tuple(growth.PRESETS),
            "growth_param": growth.all_fields(), "episode_end": train.EPISODE_ENDS,
            "stop_on": train.STOP_ON, "baseline": suite.NAMES,
            "learner": tuple(learners.NAMES) + learners.DEEP, "deep_actions": learners.DEEP_ACTIONS,
            "learning_rate_decay": learners.LEARNING_RATE_DECAYS,
            "observation": learners.OBSERVATIONS, "unvisited": policy.RULES,
            "warm_start": suite.WARM_STARTS}


def compose(overrides: Sequence[str] = ()) -> Any:
    """The configuration ``aquajax-train`` would use with these overrides (a DictConfig)."""
    from hydra import compose as hydra_compose
    from hydra import initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra

    check_overrides(overrides, sweeps=False)
    if GlobalHydra.instance().is_initialized():  # inside a Hydra app on conf/ (a leaderboard job)
        return hydra_compose(config_name="config", overrides=list(overrides))
    with initialize_config_dir(config_dir=str(conf_dir()), version_base="1.3"):
        return hydra_compose(config_name="config", overrides=list(overrides))


def groups() -> dict[str, list[str]]:
    """The config groups (conf/'s folders but hydra/, e.g. system, mdp, learner) and their options."""
    return {d.name: sorted(p.stem for p in d.glob("*.yaml")) for d in sorted(conf_dir().iterdir())
            if d.is_dir() and d.name != "hydra"}


def _check_choice(override, options: list[str]) -> None:
    from aquajax import learners

    for value in _values(override):
        if str(value) not in options:
            key = override.get_key_element().lstrip("+")
            if key == "learner" and str(value) in learners.RETIRED:
                raise ValueError(f"learner={value} was withdrawn: {learners.RETIRED[str(value)]}; allowed: {options}")
            raise ValueError(f"{key}={value!r} is unknown; allowed: {options} (conf/{override.key_or_group}/)")


def _values(override) -> list:
    """The values an override gives its key: one, or each of a sweep's (a,b / range() / choice())."""
    from hydra.core.override_parser.types import Override

    if override.is_discrete_sweep():
        values = list(override.sweep_iterator(transformer=Override._convert_value))
    elif override.is_sweep_override():  # interval(): no values to enumerate
        return []
    else:
        values = [override.value()]
    return [v for v in values if not (isinstance(v, str) and "${" in v)]  # interpolations: once composed


def parse_overrides(overrides: Sequence[str]) -> list:
    """Hydra's own parse of command-line overrides (``hydra.core.override_parser``)."""
    from hydra.core.override_parser.overrides_parser import OverridesParser

    return OverridesParser.create().parse_overrides(list(overrides))


def check_overrides(overrides: Sequence[str], sweeps: bool = True) -> None:
    """Check each override of a setting (each value of a sweep) against the schema, before Hydra
    composes it: one ``ValueError`` line naming the key as typed, the value and what is allowed
    (Hydra's own error would take several lines, and OmegaConf takes yes/on/3 for true).

    A config group's choice (``system=tank``) must be one of its files; ``hydra.*`` is Hydra's
    to check, and so is the syntax (an override Hydra cannot parse is left for it to report).
    ``sweeps=False`` (where one configuration is composed): a sweep is an error."""
    from hydra.errors import OverrideParseException

    try:
        parsed = parse_overrides(overrides)
    except OverrideParseException:  # a syntax error: Hydra's own message says where, when it composes
        return
    options, known = groups(), names()
    _check_learner_reads(parsed)
    for override in parsed:
        key = override.key_or_group
        if override.is_delete() or override.is_hydra_override() or "/" in key or override.package:
            continue
        if override.is_sweep_override() and not sweeps:
            raise ValueError(f"{override.input_line} is a sweep: give one value here (sweeps are for "
                             f"aquajax-train -m or an experiment's hydra.sweeper.params)")
        if key in options:
            _check_choice(override, options[key])
            continue
        for value in _values(override):
            try:
                schema.check_key(key, value, known)
            except KeyError as err:
                raise ValueError(err.args[0]) from None


def _check_learner_reads(parsed: list) -> None:
    """One-line ValueError where the overrides choose a deep learner and set a key only the tabular
    trainer reads (:func:`aquajax.config.schema.tables_only`), which the run would silently ignore."""
    from aquajax import learners

    chosen = [o.value() for o in parsed if o.key_or_group == "learner" and not o.is_sweep_override()]
    if not chosen or chosen[-1] not in learners.DEEP:
        return
    for override in parsed:
        if schema.tables_only(override.key_or_group) and not override.is_delete():
            raise ValueError(f"{override.input_line}: learner={chosen[-1]} does not read it (a setting of the tabular "
                             f"trainer); its length is learner.rejax.total_timesteps, its settings learner.*")


def check_command_line(argv: Sequence[str]) -> None:
    """:func:`check_overrides` on the overrides of an ``aquajax-train`` command line (Hydra's
    arguments, sweeps included); arguments Hydra would refuse are left for it to report."""
    from hydra._internal.utils import get_args_parser

    try:
        args, _ = get_args_parser().parse_known_args(list(argv))
    except SystemExit:
        return
    check_overrides(args.overrides)


def sweep_jobs(params: Mapping[str, Any], overrides: Sequence[str]) -> list[list[str]]:
    """Every job of a sweep, as ``aquajax-train -m`` (Hydra's basic sweeper) expands it: the
    cartesian product of ``params`` (``hydra.sweeper.params``: key -> ``a,b``, ``range(...)``,
    ``choice(...)``) and of any sweep in ``overrides``, whose values of a key replace those of
    ``params``. Each job is ``overrides`` (one value each) then the swept keys' values."""
    parsed = parse_overrides([f"{k}={v}" for k, v in params.items()] + list(overrides))
    choices: dict[str, list[str]] = {}
    for override in parsed:
        key = override.get_key_element()
        if override.is_discrete_sweep():
            choices[key] = [f"{key}={v}" for v in override.sweep_string_iterator()]
        elif override.is_sweep_override():
            raise ValueError(f"{override.input_line}: an interval sweeps no values a job can take")
        else:
            choices[key] = [override.input_line]
    given = [o.get_key_element() for o in parsed[len(params):]]
    order = list(dict.fromkeys(given + list(choices)))
    return [list(job) for job in itertools.product(*(choices[k] for k in order))]


def scenario(name: str, values: Mapping[str, Any] | None = None):
    """The disturbance scenario ``name`` as ``aquajax-train disturbance=<name>`` composes it, with
    ``values`` (field -> value) replaced, checked (:func:`aquajax.sim.disturbance.from_config`)."""
    from omegaconf import OmegaConf

    from aquajax.sim import disturbance

    if name not in disturbance.NAMES:
        raise ValueError(f"disturbance={name!r} is unknown; allowed: {list(disturbance.NAMES)}")
    section = OmegaConf.to_container(compose([f"disturbance={name}"]).disturbance, resolve=True)
    return disturbance.from_config(dict(section, **(values or {})))


def _to_dict(cfg: Any) -> dict:
    """Plain nested dicts and lists from a DictConfig or a mapping."""
    from omegaconf import DictConfig, OmegaConf

    if isinstance(cfg, DictConfig):
        return OmegaConf.to_container(cfg, resolve=True)
    return dict(cfg)


def input_path(path: str | Path) -> str:
    """An input file's path, a relative one taken from the directory the command was started in.

    Inside a Hydra app, where ``hydra.job.chdir=true`` moves the working directory into the run
    directory, this is ``hydra.utils.to_absolute_path`` (relative to Hydra's original working
    directory); without an initialised Hydra it is the path as given (relative to the current one).
    """
    path = str(path)
    try:
        from hydra.core.hydra_config import HydraConfig
        from hydra.utils import to_absolute_path

        if HydraConfig.initialized():
            return to_absolute_path(path)
    except Exception:  # no Hydra, or a Hydra config without its runtime section
        pass
    return path


def load_reference(cfg: Mapping) -> reference.Reference:
    """The reference trajectory of a checked configuration (:func:`aquajax.config.schema.check`)."""
    ref = cfg["reference"]
    if ref["path"]:
        return reference.load_csv(input_path(ref["path"]))
    try:
        return reference.thailand(ref["first_day"], ref["last_day"])
    except ValueError as err:
        raise ValueError(f"reference.first_day={ref['first_day']}, reference.last_day={ref['last_day']}: "
                         f"{err}") from None


def _growth(cfg: Mapping) -> growth.Coefficients:
    """The growth preset's coefficients, with those of ``growth.calibration`` (an aquajax-calibrate
    ``calibration.json`` fitted from the same preset) and then ``growth.overrides``; an unusable
    model names them."""
    preset, overrides = cfg["growth"]["preset"], dict(cfg["growth"]["overrides"])
    path = cfg["growth"].get("calibration")
    fitted = {}
    if path:
        source, fitted = calibration.coefficients_of(input_path(path))
        if source != preset:
            raise ValueError(f"growth.calibration={path!r} was fitted from growth preset {source!r}, not "
                             f"growth.preset={preset!r}; pass growth={source}")
    try:
        return growth.preset(preset, **dict(fitted, **overrides))
    except ValueError as err:
        given = ", ".join([f"growth.overrides.{k}={v:g}" for k, v in overrides.items()]
                          + ([f"growth.calibration={path}"] if path else []))
        raise ValueError(f"{err} ({given})" if given else str(err)) from None


def _tank_temperatures(sysc: Mapping, g: growth.Coefficients) -> np.ndarray:
    low, high = sysc["temp_min"], sysc["temp_max"]
    valid_low, valid_high = growth.temperature_range(g)
    if low < valid_low or high > valid_high:
        raise ValueError(f"system.temp_min={low:g}, system.temp_max={high:g}: the temperature grid lies outside "
                         f"the growth preset's {growth.temperature_range_text(g)}")
    return env.temperature_grid(sysc["n_temp"], low, high, g)


def _water(sysc: Mapping, ref: reference.Reference) -> forcing.Forcing:
    """Temperature, DO and UIA on every day of the culture period: the forcing file's, or constant."""
    horizon = ref.n_steps
    if not sysc["forcing_path"]:
        return forcing.constant(horizon + 1, T=sysc["temperature"], DO=sysc["DO"], UIA=sysc["UIA"])
    kind, path = sysc["kind"], input_path(sysc["forcing_path"])
    water = forcing.load_csv(path, int(ref.day[0]), horizon + 1, temperature=kind == "cage")
    columns = forcing.columns(path)
    if kind == "tank" and "temperature" in columns:
        used = ", ".join(f"{c} from its {c} column" if c in columns else f"{c} the non-limiting {d:g} mg/l"
                         for c, d in (("DO", forcing.DEFAULT_DO), ("UIA", forcing.DEFAULT_UIA)))
        log.warning(f"system.forcing_path {path!r}: its temperature column is ignored for a tank (the "
                    f"temperature is an action, within system.temp_min..temp_max); water used: {used}")
    return water


def _environment(cfg: Mapping, g: growth.Coefficients, ref: reference.Reference):
    """The env's static config and numeric parameters from the system and reward sections."""
    sysc, rewardc = cfg["system"], cfg["reward"]
    tank = sysc["kind"] == "tank"
    env_cfg = env.EnvConfig(
        system=sysc["kind"], n_feed=sysc["n_feed"], n_temp=sysc["n_temp"] if tank else 1, horizon=ref.n_steps,
        reward_timing=rewardc["timing"], substeps=sysc["substeps"], integrator=sysc["integrator"],
    )
    env.check_config(env_cfg)
    env_params = env.make_params(
        g, ref.weight, _water(sysc, ref), env.feed_grid(sysc["n_feed"], sysc["feed_min"], sysc["feed_max"]),
        _tank_temperatures(sysc, g) if tank else None, reward=rewardc["kind"], lam=rewardc["lam"],
        step_days=sysc["step_days"],
    )
    return env_cfg, env_params


def _water_problems(sysc: Mapping, water: forcing.Forcing, g: growth.Coefficients,
                    days: np.ndarray) -> list[str]:
    """One line per water condition outside the growth model's valid domain under ``g``.

    A cage's temperature must lie in the model's valid range (Yang: [Tmin, Tmax]; a tank's is an
    action, checked on its grid); DO must be > DOmin (at or below it sigma = 0: no growth) and UIA
    < UIAmax (at or above it v = 0), checked where the model applies them (Yang with ``apply_do_uia``
    = 1; the authors_code preset and the bioenergetics model ignore both). ``system.temperature/DO/UIA``
    are named by their key, a forcing file's values by the file, column and first culture day out
    of range.
    """
    path = sysc.get("forcing_path")
    path = input_path(path) if path else None

    def where(key: str, unit: str, values: np.ndarray, bad: np.ndarray) -> str:
        if path is None:
            return f"system.{key}={float(sysc[key])} {unit}"
        i = int(np.argmax(bad))
        return (f"system.forcing_path {path!r}: {key}={float(values[i]):.6g} {unit} on day {int(days[i])} "
                f"({int(bad.sum())} of {len(bad)} culture days)")

    f32 = np.float32  # compare as the model will see them (float32 leaves): 27.64 is not below Tmin 27.64
    problems = []
    if sysc["kind"] == "cage":
        T = np.asarray(water.T, f32)
        low, high = growth.temperature_range(g)
        bad = (T < f32(low)) | (T > f32(high))
        if bad.any():
            problems.append(f"{where('temperature', 'C', T, bad)} is outside the growth preset's "
                            f"{growth.temperature_range_text(g)}")
    limits = growth.oxygen_and_ammonia_limits(g)
    if limits is not None and getattr(g, "apply_do_uia", 1.0) > 0:
        DO, UIA = np.asarray(water.DO, f32), np.asarray(water.UIA, f32)
        bad = DO <= f32(limits[0])
        if bad.any():
            problems.append(f"{where('DO', 'mg/l', DO, bad)} must be > the growth preset's DOmin = "
                            f"{limits[0]:g} mg/l (at or below it growth stops: sigma = 0)")
        bad = UIA >= f32(limits[1])
        if bad.any():
            problems.append(f"{where('UIA', 'mg/l', UIA, bad)} must be < the growth preset's UIAmax = "
                            f"{limits[1]:g} mg/l (at or above it growth stops: v = 0)")
    return problems


def _farm_table(o: Mapping) -> tuple[np.ndarray, np.ndarray]:
    upper = farm.CHART_UPPER_G if o["farm_upper_g"] is None else o["farm_upper_g"]
    percent = farm.CHART_PERCENT if o["farm_percent"] is None else o["farm_percent"]
    try:
        return farm.check_table(upper, percent)
    except ValueError as err:
        raise ValueError(f"baseline_options.farm_upper_g={o['farm_upper_g']!r}, baseline_options.farm_percent="
                         f"{o['farm_percent']!r} (null: the built-in chart's): {err}") from None


def _baselines(cfg: Mapping) -> suite.Options:
    """Baseline names (``baselines``) and settings (``baseline_options``) of a checked configuration."""
    o = cfg["baseline_options"]
    upper, percent = _farm_table(o)
    options = suite.Options(
        names=tuple(cfg["baselines"] or ()),
        solver=control.SolverOptions(o["max_iter"], o["tol"], o["restarts"]),
        mpc_window=o["mpc_window"],
        mpc_solver=control.SolverOptions(o["mpc_max_iter"], o["mpc_tol"], 1),
        dp_weights_per_bin=o["dp_weights_per_bin"], dp_tol=o["dp_tol"], search_sweeps=o["search_sweeps"],
        fine_dw=o["fine_dw"], fine_range=tuple(o["fine_range"]),
        farm_upper_g=tuple(float(x) for x in upper), farm_percent=tuple(float(x) for x in percent),
        tank_temperature=o["tank_temperature"], weigh_every=o["weigh_every"],
        feedback_scale_range=tuple(float(x) for x in o["feedback_scale_range"]),
        feedback_scale_points=o["feedback_scale_points"],
        feedback_gains=tuple(float(x) for x in o["feedback_gains"]), feedback_factor_max=o["feedback_factor_max"],
    )
    suite.check_options(options)
    return options


def _weight_grid(cfg: Mapping, ref: reference.Reference) -> discretise.Discretiser:
    """The learner's (weight bin, time bin) grid; a warning if the reference outgrows it."""
    d = cfg["discretise"]
    w_min, w_max = ref.w0 if d["w_min"] is None else d["w_min"], d["w_max"]
    if d["w_min"] is None and not w_min < w_max:  # a w_min given is checked against w_max by the schema
        raise ValueError(f"discretise.w_max={w_max:g} g must be above the reference's stocking weight "
                         f"{w_min:g} g (discretise.w_min=null: the weight grid starts there)")
    grid = discretise.make(d["dw"], d["dt"], w_min, w_max, ref.n_steps)
    if float(np.max(ref.weight)) > w_max:
        top = grid.w_min + (grid.n_wbins - 1) * grid.dw
        log.warning(f"reference reaches {float(np.max(ref.weight)):.1f} g above discretise.w_max={w_max:g} g: "
                    f"fish above {top:.1f} g share the top weight bin")
    return grid


def _max_steps(trainc: Mapping, horizon: int) -> int:
    """Steps per episode: the culture period (``fixed``), at least it (``last_bins``)."""
    if trainc["max_steps"] is None:
        return horizon
    env.check_episode_end(trainc["episode_end"], trainc["max_steps"], horizon, prefix="train.", unset="null")
    return trainc["max_steps"]


def _learner_settings(cfg: Mapping) -> dict[str, Any]:
    """The ``learner.*`` settings of the chosen learner (:func:`aquajax.learners.settings`), by name.

    One-line ValueError where another learner's setting is set (or gridded); a tabular learner's
    own left null take its module's defaults, a deep learner's must be set (its yaml sets them)."""
    from aquajax import learners

    given, name = cfg["learner"], cfg["learner"]["name"]
    own = learners.settings(name)
    if isinstance(own, dict):  # a tabular learner's declaration: its defaults
        given = {**given, **{k: s.default for k, s in own.items() if given.get(k) is None}}
    for key, value in given.items():
        if key != "name" and value is not None and key not in own:
            raise ValueError(f"learner.{key}={value!r} is not a setting of learner={name}; its settings: {list(own)}")
    for key in cfg["grid"]:
        if key.startswith("learner.") and key[len("learner."):] not in own:
            raise ValueError(f"grid.{key} is not a setting of learner={name}; its settings: {list(own)}")
    for key in own:
        if given[key] is None:
            raise ValueError(f"learner.{key} must be set for learner={name} (conf/learner/{name}.yaml sets it)")
    return {key: given[key] for key in own}


def _table_learner_settings(cfg: Mapping) -> dict[str, Any]:
    """A tabular learner's ``learner.*`` settings; {} for a deep learner (:func:`_deep` reads its)."""
    from aquajax import learners

    return {} if cfg["learner"]["name"] in learners.DEEP else _learner_settings(cfg)


def _static(cfg: Mapping, env_cfg: env.EnvConfig, grid: discretise.Discretiser) -> train.TrainStatic:
    t = cfg["train"]
    options = tuple((k, v) for k, v in _table_learner_settings(cfg).items() if k not in LEARNER_LEAVES)
    static = train.TrainStatic(
        env=env_cfg, grid=grid, n_envs=t["envs_per_run"], episodes=t["episodes"],
        chunk=min(t["chunk"], t["episodes"]), episode_end=t["episode_end"],
        max_steps=_max_steps(t, env_cfg.horizon), stop_on=t["stop_on"], per_env_systems=t["disturbance"],
        learner=cfg["learner"]["name"], learner_options=options,
    )
    train.check_static(static)
    return static


def _learner_warnings(cfg: Mapping, own: Mapping[str, Any]) -> None:
    """The chosen learner's warnings about its settings (:func:`aquajax.learners.warnings`), at the
    largest discount and per-run values of the grid."""
    from aquajax import learners

    if not own:
        return
    gamma = max(cfg["grid"].get("agent.gamma", [cfg["agent"]["gamma"]]))
    largest = {k: max(cfg["grid"].get(f"learner.{k}", [v])) if k in LEARNER_LEAVES else v for k, v in own.items()}
    for message in learners.warnings(cfg["learner"]["name"], largest, gamma):
        log.warning(message)


def _agent(cfg: Mapping, grid: discretise.Discretiser) -> train.AgentParams:
    """The learner's hyperparameters; ``train.stop_patience_per_state`` scales with the states; the
    learner's numeric ``learner.*`` settings (:data:`LEARNER_LEAVES`, 0 where it has none)."""
    patience, per_state = cfg["train"]["stop_patience"], cfg["train"]["stop_patience_per_state"]
    if per_state is not None:
        patience = math.ceil(per_state * grid.n_states)
    own = _table_learner_settings(cfg)
    _learner_warnings(cfg, own)
    leaves = {k: jnp.float32(v) for k, v in own.items() if k in LEARNER_LEAVES}
    agent = train.AgentParams(**{k: jnp.float32(cfg["agent"][k]) for k in train.AgentParams._fields
                                 if k not in ("stop_patience", "learner")},
                              stop_patience=jnp.float32(patience), learner=leaves)
    train.check_agent(agent, cfg["learner"]["name"])
    return agent


def _grid(cfg: Mapping) -> dict[str, list]:
    """The grid's values (checked by the schema): reward names, or numbers as floats."""
    return {k: [str(v) for v in vs] if k == "reward.kind" else [float(v) for v in vs]
            for k, vs in cfg["grid"].items()}


def _check_points(setup: Setup, cfg: Mapping, g: growth.Coefficients) -> None:
    """The growth model and the water at every grid point, before anything is compiled; water outside
    the model's domain is an error unless ``system.allow_out_of_range`` (then a warning)."""
    out_of_range = {}  # message -> None, in order (a grid over growth.* may repeat one)
    for point in grid_points(setup):
        coefficients = {k[7:]: float(v) for k, v in point.items() if k.startswith("growth.")}
        at = (" (grid point " + ", ".join(f"growth.{k}={v:g}" for k, v in coefficients.items()) + ")"
              if coefficients else "")
        try:
            growth.validate(g._replace(**coefficients))
        except ValueError as err:
            raise ValueError(f"{err}{at}") from None
        for problem in _water_problems(cfg["system"], setup.params.env.forcing, g._replace(**coefficients),
                                       setup.reference.day):
            out_of_range[problem + at] = None
    for problem in out_of_range:
        if not cfg["system"]["allow_out_of_range"]:
            raise ValueError(f"{problem}; set system.allow_out_of_range=true to run it anyway")
        log.warning(f"{problem}; accepted (system.allow_out_of_range=true)")
    if cfg["system"]["kind"] == "cage":
        warning = poor_water(setup.params.env.forcing, g, setup.static.env.horizon, _water_source(cfg["system"]))
        if warning:
            log.warning(warning)


def _water_source(sysc: Mapping) -> str:
    path = sysc.get("forcing_path")
    return f"system.forcing_path {input_path(path)!r}" if path else (
        f"system.temperature={float(sysc['temperature']):g}, DO={float(sysc['DO']):g}, UIA={float(sysc['UIA']):g}")


def poor_water(water: forcing.Forcing, g: growth.Coefficients, horizon: int, source: str) -> str | None:
    """A warning (one line) when ``water`` leaves the model's fish little to grow on: the median
    over the ``horizon`` culture days of :func:`aquajax.sim.growth.water_factor` under ``g`` below
    :data:`aquajax.sim.growth.NEAR_ZERO_GROWTH`; else None."""
    factor = np.asarray(growth.water_factor(jnp.asarray(water.T), jnp.asarray(water.DO), jnp.asarray(water.UIA),
                                            g))[..., :horizon]
    median = float(np.median(factor))
    if median >= growth.NEAR_ZERO_GROWTH:
        return None
    return (f"[aquajax] warning: {source}: the water leaves the growth model's fish {100 * median:.2g} % of their "
            f"growth capacity at {float(growth.optimal_temperature(g)):g} C (median over the culture days of "
            f"{growth.model_of(g).WATER_FACTOR}): they can hardly grow, whatever they are fed")


def check_warm_start(setup: Setup, key: str = "evaluate.unvisited") -> None:
    """A warm start holds a model-based value in every entry, so its table deploys its argmax
    (``key``: the rule's key as the user typed it)."""
    if setup.q_init_from != "none" and setup.unvisited != "argmax":
        raise ValueError(f"{key}={setup.unvisited} needs agent.q_init_from=none; allowed with "
                         f"agent.q_init_from={setup.q_init_from}: argmax (every entry of a warm-started table "
                         "holds a model-based value)")


def resolve(cfg: Any) -> Setup:
    """Typed, validated settings from a configuration (DictConfig or nested dict).

    Every value is checked against the schema first (:func:`aquajax.config.schema.check`; keys left
    out take their defaults), then what needs the model, the reference or a file."""
    from aquajax.sim import disturbance

    cfg = schema.check(_to_dict(cfg), names())
    scenario = disturbance.from_config(cfg["disturbance"])
    g = _growth(cfg)
    ref = load_reference(cfg)
    env_cfg, env_params = _environment(cfg, g, ref)
    grid = _weight_grid(cfg, ref)
    t = cfg["train"]
    setup = Setup(
        experiment=cfg["experiment"], mdp=cfg["mdp_name"], reward=cfg["reward"]["kind"], reference=ref,
        static=_static(cfg, env_cfg, grid), params=train.TrainParams(env_params, _agent(cfg, grid)),
        grid=_grid(cfg), seeds=t["seeds"], seed=cfg["seed"],
        harvest_at_last_bins=cfg["evaluate"]["harvest_at_last_bins"], unvisited=cfg["evaluate"]["unvisited"],
        baselines=_baselines(cfg),
        stocking=cfg["system"]["stocking"], train_disturbance=scenario if t["disturbance"] else None,
        train_disturbance_seed=t["disturbance_seed"], learner=cfg["learner"]["name"],
        q_init_from=cfg["agent"]["q_init_from"],
    )
    check_warm_start(setup)
    _check_points(setup, cfg, g)
    return _deep(setup, cfg)


def _deep(setup: Setup, cfg: Mapping) -> Setup:
    """``setup`` with a deep learner's settings (``Setup.deep``), checked against rejax's agent
    (:func:`aquajax.config.deep.check`); unchanged for a tabular learner."""
    from aquajax import learners

    if setup.learner not in learners.DEEP:
        return setup
    if setup.grid:
        raise ValueError(f"grid={setup.grid} needs a tabular learner; learner={setup.learner} trains one "
                         f"configuration (a sweep: aquajax-train -m)")
    if setup.q_init_from != "none":
        raise ValueError(f"agent.q_init_from={setup.q_init_from} warm-starts a table; learner={setup.learner} "
                         "allows none")

    deep = _learner_settings(cfg)
    deep_settings.check(setup.learner, deep)
    return setup._replace(deep=deep)


def grid_points(setup: Setup) -> list[dict[str, float]]:
    """The cartesian product of the grid, as a list of {key: value} (one empty point if no grid)."""
    keys = list(setup.grid)
    return [dict(zip(keys, combo, strict=True)) for combo in itertools.product(*(setup.grid[k] for k in keys))]


def apply_point(params: train.TrainParams, point: Mapping[str, float | str]) -> train.TrainParams:
    """``params`` with the grid values of ``point`` substituted."""
    for key, value in point.items():
        if key.startswith("growth."):
            coefficients = params.env.growth._replace(**{key[7:]: jnp.float32(value)})
            params = params._replace(env=params.env._replace(growth=coefficients))
            continue
        group, field = GRID_KEYS[key]
        leaf = jnp.asarray(rewards.weights(value) if key == "reward.kind" else np.float32(value))
        part = getattr(params, group)
        if field.startswith("learner."):  # a learner's per-run setting: a leaf of AgentParams.learner
            part = part._replace(learner={**part.learner, field[len("learner."):]: leaf})
        else:
            part = part._replace(**{field: leaf})
        params = params._replace(**{group: part})
    return params


def batch(setup: Setup) -> tuple[train.TrainParams, jax.Array, list[dict[str, float]]]:
    """Params and keys with a leading run axis R = points x seeds (point-major).

    Run ``p * seeds + i`` is grid point ``p`` with seed ``i``; seed ``i`` uses the
    same key at every grid point, so points differ only in their hyperparameters.
    """
    points = grid_points(setup)
    per_point = [apply_point(setup.params, p) for p in points]
    stacked = jax.tree_util.tree_map(
        lambda *xs: jnp.repeat(jnp.stack([jnp.asarray(x) for x in xs]), setup.seeds, axis=0), *per_point
    )
    seed_keys = jax.random.split(jax.random.PRNGKey(setup.seed), setup.seeds)
    keys = jnp.tile(seed_keys, (len(points), 1))
    if setup.static.per_env_systems:
        stacked = stacked._replace(envs=training_systems(setup, stacked.env, len(points)))
    if setup.q_init_from != "none":
        stacked = stacked._replace(q0=warm_tables(setup, stacked))
    return stacked, keys, points


def warm_tables(setup: Setup, params: train.TrainParams) -> jax.Array:
    """Each run's initial table (R, S, A) under ``agent.q_init_from``, solved once per grid point
    (:func:`aquajax.baselines.suite.warm_tables`) on the point's nominal system; rows beyond the
    grid's states (a padded batch) start at 0."""
    s, n = setup.static, setup.seeds
    first = jax.tree_util.tree_map(lambda x: x[::n], params)
    q = suite.warm_tables(setup.q_init_from, setup.baselines, first.env, first.agent.gamma, s.env, s.grid,
                          s.episode_end, s.max_steps)
    q = np.pad(q, ((0, 0), (0, train.table_states(s) - q.shape[1]), (0, 0)))
    return jnp.repeat(jnp.asarray(q, jnp.float32), n, axis=0)


def training_systems(setup: Setup, nominal: env.EnvParams, n_points: int, cages: int | None = None) -> env.EnvParams:
    """Each env's own disturbed system, leaves (R, E, ...): seed i draws its E cages
    (``cages``, default ``train.envs_per_run``) from ``fold_in(PRNGKey(train_disturbance_seed), i)``,
    the same cages at every grid point; ``nominal`` has leaves (R, ...)."""
    from aquajax.sim import disturbance

    n = setup.static.n_envs if cages is None else cages
    base = jax.random.PRNGKey(setup.train_disturbance_seed)
    keys = jnp.tile(jax.vmap(lambda i: jax.random.fold_in(base, i))(jnp.arange(setup.seeds)), (n_points, 1))
    draw = jax.jit(jax.vmap(lambda k, p: disturbance.draw(k, p, setup.train_disturbance, n, setup.static.env.system)))
    return draw(keys, nominal)


def fingerprint(setup: Setup) -> str:
    """Hash of everything that decides a run's results: its settings, grid and seeds."""
    from aquajax.training import checkpoint

    return checkpoint.fingerprint({"settings": describe(setup), "grid": setup.grid,
                                   "reference": np.asarray(setup.reference.weight).round(6).tolist()})


def _as_given(x) -> float:
    """A float32 leaf as the shortest decimal that rounds to it (0.1, not 0.10000000149011612)."""
    return float(np.format_float_positional(np.float32(x), unique=True, trim="-"))


def _described_learner(setup: Setup) -> dict[str, Any]:
    """``{"learner_settings": {key: value}}``, the learner's ``learner.*`` settings, or {} for a
    learner without any (so a Q-learning run's description, and fingerprint, stay as they were)."""
    from aquajax import learners

    if setup.deep is not None:
        return {"learner_settings": setup.deep}
    own = dict(setup.static.learner_options)
    for key in learners.settings(setup.learner):
        if key in LEARNER_LEAVES:
            own[key] = _as_given(setup.params.agent.learner[key])
    return {"learner_settings": own} if own else {}


def _described_warm_start(setup: Setup) -> dict[str, Any]:
    """``{"q_init_from": kind, "warm_start_options": {...}}`` (the settings its tables are solved
    with), or {} without a warm start (so other runs' descriptions, and fingerprints, stay as they were)."""
    o = setup.baselines
    used = {"dp": ("dp_weights_per_bin", "dp_tol"), "fine_dp": ("fine_dw", "fine_range")}.get(setup.q_init_from)
    return {} if used is None else {"q_init_from": setup.q_init_from,
                                    "warm_start_options": {k: getattr(o, k) for k in used}}


def describe(setup: Setup) -> dict[str, Any]:
    """A JSON-ready summary of the resolved settings (for outputs and reports)."""
    s = setup.static
    out = {
        "experiment": setup.experiment, "mdp": setup.mdp, "learner": setup.learner,
        "system": s.env.system, "reward": setup.reward, "reward_timing": s.env.reward_timing,
        "n_actions": s.env.n_actions, "horizon_steps": s.env.horizon,
        "n_states": s.grid.n_states, "n_wbins": s.grid.n_wbins, "n_tbins": s.grid.n_tbins,
        "dw": s.grid.dw, "dt": s.grid.dt, "envs_per_run": s.n_envs, "episodes": s.episodes,
        "episode_end": s.episode_end, "max_steps": s.max_steps, "stop_on": s.stop_on,
        "seeds": setup.seeds, "seed": setup.seed, "reference": setup.reference.name,
        "harvest_at_last_bins": setup.harvest_at_last_bins, "unvisited": setup.unvisited,
        "baselines": list(setup.baselines.names),
        "train_disturbance": None if setup.train_disturbance is None else dict(
            setup.train_disturbance._asdict(), seed=setup.train_disturbance_seed), "stocking": setup.stocking,
        "agent": {k: _as_given(v) for k, v in setup.params.agent._asdict().items() if k != "learner"},
        **_described_learner(setup), **_described_warm_start(setup),
        "lam": _as_given(setup.params.env.lam), "step_days": _as_given(setup.params.env.step_days),
        "growth": {k: _as_given(v) for k, v in setup.params.env.growth._asdict().items()},
        "feed_levels": np.asarray(setup.params.env.feed_levels).round(6).tolist(),
        "temperatures": np.asarray(setup.params.env.temperatures).round(6).tolist(),
    }
    if setup.deep is not None:  # the tabular trainer's settings, which a deep learner does not read
        for key in TABULAR_ONLY:
            out.pop(key)
    return out


# describe()'s keys that only the tabular trainer reads (left out of a deep learner's description)
TABULAR_ONLY = ("envs_per_run", "episodes", "episode_end", "max_steps", "stop_on", "unvisited", "agent",
                "harvest_at_last_bins")
