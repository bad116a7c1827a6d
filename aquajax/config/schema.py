"""The configuration's schema: a dataclass per section of ``conf/config.yaml``, in Hydra's ConfigStore.

:class:`Config` is stored as ``base_config``, the first entry of config.yaml's defaults list, so
Hydra composes every configuration (config.yaml, the groups under ``conf/``, experiments,
command-line overrides) onto these typed fields: a key that is not here, or a value of the wrong
type in a config file, fails when the configuration is composed.

What each key allows sits beside it, in its field's metadata (:func:`setting`): a range
(:class:`Rule`), a list of names, or a check of its own. One validator reads it:
:func:`check` a whole configuration (before anything is compiled, see
:func:`aquajax.config.resolve`), :func:`check_key` one key's value as the user typed it on the
command line (before Hydra composes it, see :func:`aquajax.config.check_overrides`). Either
fails with one ``ValueError`` line that names the key as the user types it, the value and what
is allowed::

    train.envs_per_run=0 is out of range; allowed: a whole number >= 1 (envs feeding one table)

The fields marked ``grid=`` are the numeric hyperparameters a ``grid`` may vary
(:func:`grid_keys`). Names owned by other modules (systems, rewards, baselines, learners, ...)
are passed in as ``names`` (:func:`aquajax.config.names`). What the learners own is read from
them: the ``learner.*`` keys of the tabular learners with their defaults and ranges
(:func:`aquajax.learners.declared`), and the ``agent.*`` ranges (``learners.AGENT_RULES``), so each
is written once. The disturbance section's ranges are those of :mod:`aquajax.sim.disturbance`,
which checks them (its ``Scenario`` is the section's Python form).

Booleans are checked here, not by OmegaConf alone: OmegaConf would take ``yes``, ``on`` or ``3``
for true, where a setting of aquajax is ``true`` or ``false``.
"""

import copy
import dataclasses
import difflib
import math
import types
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, Union, get_args, get_origin, get_type_hints

from hydra.core.config_store import ConfigStore

from aquajax import learners
from aquajax.baselines import suite
from aquajax.ranges import Rule, above, at_least

Names = Mapping[str, Sequence[str]]
# A number, kept as written where OmegaConf holds it (10 stays 10, so that Table 4's sweep directories
# read dw10_dt7, as ``dw${discretise.dw}`` did before the schema); :func:`check` gives it as a float.
Number = int | float


def setting(default: Any, rule: Rule | None = None, *, names: str | None = None,
            choices: Sequence[str] | None = None, grid: tuple[str, str] | None = None, check: Callable | None = None,
            what: str | None = None, tables: bool = False):
    """A field of the schema and what it allows.

    Args:
      default: its value when a configuration leaves it out (that of the default configuration).
      rule: the range of a number.
      names: the key of ``names`` whose entries the value (or each entry of a list) must be.
      choices: the names a string may take, where the setting's owner lists them itself.
      grid: where a ``grid`` over this key goes in the trainer's parameters (group, field).
      check: ``check(key, value, names) -> value``, for what the rest cannot say.
      what: the type, as an error states it, where the field's annotation says too little.
      tables: read by the tabular trainer only (a deep learner's run refuses it: :func:`tables_only`).
    """
    meta = {k: v for k, v in dict(rule=rule, names=names, choices=choices, grid=grid, check=check,
                                  what=what).items() if v is not None}
    if tables:
        meta["tables"] = True
    if isinstance(default, (list, dict)):
        return field(default_factory=lambda: copy.deepcopy(default), metadata=meta)
    return field(default=default, metadata=meta)


def section(cls):
    return field(default_factory=cls)


# ----------------------------------------------------------------------------- checks of their own


def _baseline_names(key: str, value: list, names: Names) -> list:
    unknown = [n for n in value if n not in names["baseline"]]
    if unknown:
        raise ValueError(f"{key}={value!r}: unknown baseline(s) {unknown}; allowed: {list(names['baseline'])}")
    if len(set(value)) != len(value):
        raise ValueError(f"{key}={value!r} lists a baseline twice")
    return value


def _growth_overrides(key: str, value: dict, names: Names) -> dict:
    for name in value:
        if name not in names["growth_param"]:
            raise ValueError(f"{key}.{name} is not a growth parameter; allowed: {list(names['growth_param'])}")
    return value


def _rejax_settings(key: str, value: dict, names: Names) -> dict:
    """rejax's keywords: numbers, booleans, names and lists of them (which ones rejax reads is
    checked against the agent's class, in aquajax.config)."""
    for name, v in value.items():
        entries = v if isinstance(v, list) else [v]
        if name == "agent_kwargs" and isinstance(v, Mapping):
            entries = [x for y in v.values() for x in (y if isinstance(y, list) else [y])]
        if not all(isinstance(x, (bool, int, float, str)) for x in entries):
            raise ValueError(f"{key}.{name}={v!r} must be a number, true/false, a name or a list of them")
    return value


def _observations(key: str, value: list, names: Names) -> list:
    unknown = [n for n in value if n not in names["observation"]]
    if unknown or len(set(value)) != len(value):
        raise ValueError(f"{key}={value!r}: each entry once, from {list(names['observation'])}")
    return value


_GROWTH_VALUE = setting(0.0)  # a grid's value of growth.<field>: any finite number (the model checks it)


def _grid(key: str, value: dict, names: Names) -> dict:
    """The grid's values, each checked as the key it varies (``grid.agent.gamma=1.5 ...``)."""
    keys = grid_keys()
    out = {}
    for name, values in value.items():
        name = str(name)
        if name in keys:
            f, tp = field_at(name)
        elif name.startswith("growth.") and name[7:] in names["growth_param"]:
            f, tp = _GROWTH_VALUE, Number
        else:
            raise ValueError(f"grid key {name!r} is not a numeric hyperparameter; allowed: {sorted(keys)} "
                             f"or growth.<field>")
        if not isinstance(values, (list, tuple)) or not values:
            raise ValueError(f"{key}.{name}={values!r} must be a non-empty list")
        out[name] = [check_value(f"{key}.{name}", f, tp, v, names) for v in values]
    return out


# ----------------------------------------------------------------------------- the sections


@dataclass
class ReferenceConfig:
    path: str | None = setting(None)  # CSV day,weight; replaces the built-in Thailand curve
    first_day: int = setting(1, at_least(0))
    last_day: int = setting(336, at_least(1))


def _learners_own() -> list[tuple[str, Any, dataclasses.Field]]:
    """A field per ``learner.*`` setting the tabular learners declare (:func:`aquajax.learners.declared`),
    null unless set: the chosen learner's defaults fill them when the configuration is resolved."""
    kinds = {bool: bool, int: int, float: Number, str: str}
    return [(key, kinds[type(s.default)] | None,
             setting(None, s.rule, choices=s.choices, grid=("agent", f"learner.{key}") if s.per_run else None))
            for key, s in learners.declared().items()]


# The learner and its own settings: ``name`` (a learner of aquajax.learners), the settings the tabular
# learners' modules declare, and the deep learner's (learner=ppo, aquajax.experiment.deeprun),
# which their conf/learner/<name>.yaml sets. Setting one the chosen learner does not read is an error
# (aquajax.config).
LearnerConfig = dataclasses.make_dataclass("LearnerConfig", [
    ("name", str, setting("q_learning", names="learner")),
    *_learners_own(),
    ("rejax", dict[str, Any] | None, setting(None, check=_rejax_settings)),  # rejax's keywords, e.g. total_timesteps
    ("actions", str | None, setting(None, names="deep_actions")),  # grid (the table's), continuous, continuous_bounds
    ("observe", list[str] | None, setting(None, check=_observations)),  # additions to [w, t, w_ref]: water, error
    ("learning_rate_decay", str | None, setting(None, names="learning_rate_decay")),  # none, or linear to 0 (PPO)
    ("chunks", int | None, setting(None, at_least(1, " (training chunks: progress and checkpoint after each)"))),
    ("cages", int | None, setting(None, at_least(1, " (disturbed cages per seed, train.disturbance=true)"))),
])


@dataclass
class AuthorsCodeValues:  # system.authors_code: the authors' public code's values (mdp=authors_code)
    t_eps: Number = setting(500.0, above(0, " episodes"))
    stop_patience_per_state: Number = setting(0.7, at_least(0), tables=True)
    temp_min: Number | None = setting(None)
    temp_max: Number | None = setting(None)


@dataclass
class TunedValues:  # system.tuned: the tuned default learner's values (mdp=tuned)
    n_feed: int = setting(11, at_least(2, " (the feeding grid needs >= 2 levels)"))
    t_eps: Number = setting(1000.0, above(0, " episodes"))


@dataclass
class SystemConfig:
    kind: str = setting("cage", names="system")
    n_feed: int = setting(6, at_least(2, " (the feeding grid needs >= 2 levels)"))
    feed_min: Number = setting(0.01)  # with feed_max: 0 < low < high <= 1 (_feeding)
    feed_max: Number = setting(1.0)
    temperature: Number = setting(29.7)  # degC; within the growth preset's range (aquajax.config)
    n_temp: int = setting(1, at_least(1))  # a tank's: >= 2 (_tank_temperatures)
    temp_min: Number | None = setting(None)
    temp_max: Number | None = setting(None)
    DO: Number = setting(5.0, at_least(0, " mg/l"))
    UIA: Number = setting(0.0, at_least(0, " mg/l"))
    forcing_path: str | None = setting(None)
    allow_out_of_range: bool = setting(False)
    stocking: int = setting(1000, at_least(1, " (fish per cage or tank)"))
    step_days: Number = setting(1.0, above(0, " (days of growth per decision)"), grid=("env", "step_days"))
    substeps: int = setting(1, at_least(1))
    integrator: str = setting("euler", names="integrator")
    authors_code: AuthorsCodeValues = section(AuthorsCodeValues)
    tuned: TunedValues = section(TunedValues)


@dataclass
class GrowthConfig:
    preset: str = setting("thailand", names="growth_preset")
    overrides: dict[str, Number] = setting({}, check=_growth_overrides)  # the preset's model's coefficient -> value
    calibration: str | None = setting(None)  # an aquajax-calibrate calibration.json: its coefficients, then overrides


@dataclass
class RewardConfig:
    kind: str = setting("l2", names="reward", grid=("env", "reward_weights"))
    lam: Number = setting(0.5, at_least(0), grid=("env", "lam"))
    timing: str = setting("current", names="timing")


@dataclass
class DisturbanceConfig:  # the fields of aquajax.sim.disturbance.Scenario, whose ranges it checks
    name: str = setting("none")
    temperature_offset_sd: Number = setting(0.0)
    temperature_ar1_sd: Number = setting(0.0)
    temperature_ar1_rho: Number = setting(0.0)
    seasonal_amplitude: Number = setting(0.0)
    seasonal_phase_day: Number = setting(0.0)
    do_events: Number = setting(0.0)
    do_event_days: int = setting(0)
    do_low: Number = setting(0.0)
    do_high: Number = setting(0.0)
    uia_events: Number = setting(0.0)
    uia_event_days: int = setting(0)
    uia_low: Number = setting(0.0)
    uia_high: Number = setting(0.0)
    h_rel_sd: Number = setting(0.0)
    kmin_rel_sd: Number = setting(0.0)
    stocking_rel_sd: Number = setting(0.0)


@dataclass
class AgentConfig:
    """The tables' learning: every key is read by the tabular trainer only (``tables=True``)."""

    alpha: Number = setting(0.1, learners.AGENT_RULES["alpha"], grid=("agent", "alpha"), tables=True)
    gamma: Number = setting(0.8, learners.AGENT_RULES["gamma"], grid=("agent", "gamma"), tables=True)
    eps0: Number = setting(0.9, learners.AGENT_RULES["eps0"], grid=("agent", "eps0"), tables=True)
    t_eps: Number = setting(6000.0, learners.AGENT_RULES["t_eps"], grid=("agent", "t_eps"), tables=True)
    q_init: Number = setting(0.0, grid=("agent", "q_init"), tables=True)  # finite: the schema takes finite numbers
    q_init_max_feed: Number = setting(0.0, grid=("agent", "q_init_max_feed"), tables=True)
    q_init_from: str = setting("none", names="warm_start", tables=True)  # none (q_init), dp, fine_dp


@dataclass
class DiscretiseConfig:
    dw: Number = setting(10.0, above(0, " g"))
    dt: int = setting(7, at_least(1, " days"))
    w_min: Number | None = setting(None, above(0, " g"))
    w_max: Number = setting(400.0, above(0, " g"))


@dataclass
class TrainConfig:
    episodes: int = setting(15000, at_least(1), tables=True)
    seeds: int = setting(10, at_least(1))
    envs_per_run: int = setting(1, at_least(1, " (envs feeding one table)"), tables=True)
    disturbance: bool = setting(False)
    disturbance_seed: int = setting(0)
    chunk: int = setting(250, at_least(1, " (episodes per jitted chunk)"), tables=True)
    episode_end: str = setting("fixed", names="episode_end", tables=True)
    max_steps: int | None = setting(None, at_least(1), tables=True)
    stop_patience: int = setting(1, learners.AGENT_RULES["stop_patience"], grid=("agent", "stop_patience"),
                                 tables=True)
    stop_patience_per_state: Number | None = setting(None, at_least(0), tables=True)
    stop_on: str = setting("table", names="stop_on", tables=True)


@dataclass
class EvaluateConfig:
    harvest_at_last_bins: bool = setting(False)
    unvisited: str = setting("argmax", names="unvisited")  # aquajax.tabular.policy.RULES


_BASE = suite.Options()  # the baselines' defaults
_RULES = suite.OPTION_RULES  # and their ranges


@dataclass
class BaselineOptions:
    """``baseline_options``: the baselines' settings; their defaults and ranges are those of
    :class:`aquajax.baselines.suite.Options` and ``suite.OPTION_RULES`` (written there once)."""

    max_iter: int = setting(_BASE.solver.max_iter, _RULES["max_iter"])
    tol: Number = setting(_BASE.solver.tol, _RULES["tol"])
    restarts: int = setting(_BASE.solver.restarts, _RULES["restarts"])
    mpc_window: int = setting(_BASE.mpc_window, _RULES["mpc_window"])
    mpc_max_iter: int = setting(_BASE.mpc_solver.max_iter, _RULES["mpc_max_iter"])
    mpc_tol: Number = setting(_BASE.mpc_solver.tol, _RULES["mpc_tol"])
    dp_weights_per_bin: int = setting(_BASE.dp_weights_per_bin, _RULES["dp_weights_per_bin"])
    dp_tol: Number = setting(_BASE.dp_tol, _RULES["dp_tol"])
    search_sweeps: int = setting(_BASE.search_sweeps, _RULES["search_sweeps"])
    fine_dw: Number = setting(_BASE.fine_dw, _RULES["fine_dw"])
    fine_range: list[Number] = setting(list(_BASE.fine_range), _RULES["fine_range"])
    farm_upper_g: list[Number] | None = setting(None)  # None: the chart's (suite.Options); checked by baselines.farm
    farm_percent: list[Number] | None = setting(None)
    tank_temperature: Number | None = setting(_BASE.tank_temperature)
    weigh_every: int = setting(_BASE.weigh_every, _RULES["weigh_every"])
    feedback_scale_range: list[Number] = setting(list(_BASE.feedback_scale_range), _RULES["feedback_scale_range"])
    feedback_scale_points: int = setting(_BASE.feedback_scale_points, _RULES["feedback_scale_points"])
    feedback_gains: list[Number] = setting(list(_BASE.feedback_gains), _RULES["feedback_gains"])
    feedback_factor_max: Number = setting(_BASE.feedback_factor_max, _RULES["feedback_factor_max"])


@dataclass
class OutputConfig:
    figures: bool = setting(True)
    progress: bool = setting(True)


DEFAULT_BASELINES = ["oracle", "mpc", "dp", "table_search", "dp_fine", "farm_table", "constant", "feedback", "inverse",
                     "inverse_continuous"]


@dataclass
class Config:
    """Every key of ``conf/config.yaml`` (see its comments for what each does)."""

    experiment: str | None = setting(None)
    mdp_name: str | None = setting(None)
    seed: int = setting(0)
    resume: bool = setting(False)
    overwrite: bool = setting(False)
    reference: ReferenceConfig = section(ReferenceConfig)
    learner: LearnerConfig = section(LearnerConfig)
    system: SystemConfig = section(SystemConfig)
    growth: GrowthConfig = section(GrowthConfig)
    reward: RewardConfig = section(RewardConfig)
    disturbance: DisturbanceConfig = section(DisturbanceConfig)
    agent: AgentConfig = section(AgentConfig)
    discretise: DiscretiseConfig = section(DiscretiseConfig)
    train: TrainConfig = section(TrainConfig)
    grid: dict[str, Any] = setting({}, check=_grid)  # key -> list of values
    evaluate: EvaluateConfig = section(EvaluateConfig)
    baselines: list[str] | None = setting(DEFAULT_BASELINES, check=_baseline_names,
                                             what="a list, e.g. [oracle, dp] or [] for none")
    baseline_options: BaselineOptions = section(BaselineOptions)
    output: OutputConfig = section(OutputConfig)


ConfigStore.instance().store(name="base_config", node=Config)


# ----------------------------------------------------------------------------- the schema's keys


def leaves(cls: type = Config, prefix: str = "") -> Iterator[tuple[str, dataclasses.Field, Any]]:
    """(key, field, type) of every setting under ``cls``, e.g. ("train.envs_per_run", ..., int)."""
    hints = get_type_hints(cls)
    for f in dataclasses.fields(cls):
        key = f"{prefix}{f.name}"
        if dataclasses.is_dataclass(hints[f.name]):
            yield from leaves(hints[f.name], key + ".")
        else:
            yield key, f, hints[f.name]


def _walk(key: str) -> tuple[dataclasses.Field | None, Any, str]:
    """(field, type, the rest of ``key`` inside a mapping setting, e.g. "rho" of growth.overrides.rho)
    of a key; (None, the section's class, "") for a section; KeyError if it is no setting."""
    cls, parts = Config, key.split(".")
    for i, part in enumerate(parts):
        known = {f.name: f for f in dataclasses.fields(cls)}
        if part not in known:
            where = ".".join(parts[:i]) or "the configuration"
            near = difflib.get_close_matches(part, list(known), n=1)
            hint = f"did you mean {'.'.join([*parts[:i], near[0]])}? " if near else ""
            raise KeyError(f"{key} is not a setting; {hint}{where} has {list(known)}")
        tp = get_type_hints(cls)[part]
        if dataclasses.is_dataclass(tp):
            cls = tp
        elif i == len(parts) - 1 or get_origin(_optional(tp)[0]) is dict:
            return known[part], tp, ".".join(parts[i + 1:])
        else:
            raise KeyError(f"{key} is not a setting: {'.'.join(parts[:i + 1])} is one")
    return None, cls, ""


def field_at(key: str) -> tuple[dataclasses.Field, Any]:
    """The field and type of a setting's key, e.g. "agent.alpha"; KeyError if it is none."""
    f, tp, rest = _walk(key)
    if f is None or rest:
        raise KeyError(f"{key} is not a setting")
    return f, tp


def tables_only(key: str) -> bool:
    """Whether ``key`` is read by the tabular trainer only: a field marked ``tables=``."""
    try:
        found, _, _ = _walk(key)
    except KeyError:
        return False
    return found is not None and found.metadata.get("tables", False)


def grid_keys() -> dict[str, tuple[str, str]]:
    """Key -> (group, field) in the trainer's parameters, for every key a ``grid`` may vary
    (besides ``growth.<field>`` for every coefficient of a growth model, ``aquajax.sim.growth``)."""
    return {key: f.metadata["grid"] for key, f, _ in leaves() if "grid" in f.metadata}


# ----------------------------------------------------------------------------- the validator

_WHAT = {int: "a whole number", Number: "a finite number", str: "a string", bool: "true or false"}


class _Mismatch(Exception):
    pass


def _optional(tp: Any) -> tuple[Any, bool]:
    """(``tp`` without None, whether it allows None): ``X | None`` -> (X, True)."""
    args = get_args(tp)
    if get_origin(tp) in (Union, types.UnionType) and type(None) in args:
        rest = tuple(a for a in args if a is not type(None))
        return (rest[0] if len(rest) == 1 else Number), True
    return tp, False


def _scalar(tp: Any, value: Any) -> Any:
    """``value`` as OmegaConf would convert it to ``tp`` (but booleans: true or false only)."""
    if tp is bool:
        if isinstance(value, bool):
            return value
    elif tp is int:
        if type(value) in (int, str):
            try:
                return int(value)
            except ValueError:
                pass
    elif tp == Number:
        if type(value) in (int, float) and math.isfinite(value):
            return float(value)
    elif tp is str:
        if not isinstance(value, (list, tuple, Mapping)):
            return str(value)
    elif tp is Any:
        return value
    raise _Mismatch


def _typed(tp: Any, value: Any) -> Any:
    """``value`` converted to the annotation ``tp``; _Mismatch if it is not one."""
    tp, optional = _optional(tp)
    if value is None and optional:
        return None
    if get_origin(tp) in (list,):
        if not isinstance(value, (list, tuple)):
            raise _Mismatch
        return [_typed(get_args(tp)[0], v) for v in value]
    if get_origin(tp) in (dict,):
        if not isinstance(value, Mapping):
            raise _Mismatch
        return {str(k): _typed(get_args(tp)[1], v) for k, v in value.items()}
    return _scalar(tp, value)


def _what(tp: Any) -> str:
    tp, _ = _optional(tp)
    if get_origin(tp) in (list,):
        return f"a list of {_what(get_args(tp)[0])[2:]}s"
    if get_origin(tp) in (dict,):
        return "a mapping"
    return _WHAT.get(tp, "a value")


def check_value(key: str, f: dataclasses.Field, tp: Any, value: Any, names: Names) -> Any:
    """One key's value, typed and checked against its field; one-line ValueError otherwise."""
    try:
        value = _typed(tp, value)
    except _Mismatch:
        raise ValueError(f"{key}={value!r} must be {f.metadata.get('what') or _what(tp)}") from None
    if value is None:
        return None
    meta = f.metadata
    if "names" in meta and not isinstance(value, list) and value not in names[meta["names"]]:
        raise ValueError(f"{key}={value!r} is unknown; allowed: {list(names[meta['names']])}")
    if "choices" in meta and value not in meta["choices"]:
        raise ValueError(f"{key}={value!r} is unknown; allowed: {list(meta['choices'])}")
    if "rule" in meta and not meta["rule"].ok(value):
        whole = "a whole number " if _optional(tp)[0] is int else ""
        raise ValueError(f"{key}={value!r} is out of range; allowed: {whole}{meta['rule'].allowed}")
    if "check" in meta:
        value = meta["check"](key, value, names)
    return value


def check_key(key: str, value: Any, names: Names) -> None:
    """Check one value of ``key`` as given on the command line; KeyError if ``key`` is no setting.

    A key inside a mapping setting (``growth.overrides.rho=0.9``) is checked as an entry of it; a
    whole section (``train={...}``) is left to :func:`check`, which sees it composed."""
    f, tp, rest = _walk(key)
    if f is None:
        return
    if not rest:
        check_value(key, f, tp, value, names)
        return
    entry = get_args(_optional(tp)[0])[1]
    try:
        value = _typed(entry, value)
    except _Mismatch:
        raise ValueError(f"{key}={value!r} must be {_what(entry)}") from None
    if "check" in f.metadata:
        f.metadata["check"](key[: -len(rest) - 1], {rest: value}, names)


def _section(cls: type, values: Any, prefix: str, names: Names) -> dict:
    """A section's values, each typed and checked, the missing ones at their defaults."""
    if dataclasses.is_dataclass(values):
        values = dataclasses.asdict(values)
    known = {f.name: f for f in dataclasses.fields(cls)}
    if not isinstance(values, Mapping):
        raise ValueError(f"{prefix.rstrip('.')}={values!r} must be a mapping of {list(known)}")
    unknown = sorted(str(k) for k in values if k not in known)
    if unknown:
        raise ValueError(f"{prefix}{unknown[0]} is not a setting; allowed: {list(known)}")
    hints = get_type_hints(cls)
    out = {}
    for name, f in known.items():
        if name in values:
            value = values[name]
        else:
            value = f.default_factory() if f.default_factory is not dataclasses.MISSING else f.default
        if dataclasses.is_dataclass(hints[name]):
            out[name] = _section(hints[name], value, f"{prefix}{name}.", names)
        else:
            out[name] = check_value(f"{prefix}{name}", f, hints[name], value, names)
    return out


def _feeding(cfg: dict) -> None:
    s = cfg["system"]
    if not 0 < s["feed_min"] < s["feed_max"] <= 1:
        raise ValueError(f"system.feed_min={s['feed_min']!r}, system.feed_max={s['feed_max']!r}: the feeding "
                         f"levels must satisfy 0 < low < high <= 1")


def _tank_temperatures(cfg: dict) -> None:
    s = cfg["system"]
    if s["kind"] != "tank":
        return
    if s["n_temp"] < 2:
        raise ValueError(f"system.n_temp={s['n_temp']!r} is out of range for system.kind='tank'; allowed: a whole "
                         f"number >= 2 (the temperature grid needs >= 2 levels)")
    low, high = s["temp_min"], s["temp_max"]
    if low is None or high is None or not low < high:
        raise ValueError(f"system.temp_min={low!r}, system.temp_max={high!r}: a tank's temperature grid needs "
                         f"temp_min < temp_max (degC)")


def _weight_grid(cfg: dict) -> None:
    d = cfg["discretise"]
    if d["w_min"] is not None and not d["w_min"] < d["w_max"]:
        raise ValueError(f"discretise.w_min={d['w_min']!r} must be < discretise.w_max={d['w_max']!r} (g)")


def _reference_days(cfg: dict) -> None:
    r = cfg["reference"]
    if r["path"] is None and not r["first_day"] < r["last_day"]:
        raise ValueError(f"reference.first_day={r['first_day']!r} must be < reference.last_day={r['last_day']!r}")


ACROSS_KEYS = (_feeding, _tank_temperatures, _weight_grid, _reference_days)  # checks of several keys at once


def check(cfg: Mapping, names: Names) -> dict:
    """A whole configuration as plain dicts and lists, every value typed and checked, every
    missing key at its default; one-line ValueError naming the first bad key otherwise.

    What needs the growth model, the reference or a file (water within the model's domain, the
    tank's temperatures within [Tmin, Tmax], the episode length) is checked by
    :func:`aquajax.config.resolve` once these values are known good."""
    out = _section(Config, cfg, "", names)
    for across in ACROSS_KEYS:
        across(out)
    return out
