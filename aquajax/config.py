"""Resolve a Hydra/OmegaConf configuration, once and outside jit, into typed settings.

:func:`resolve` validates every value (one-line ``ValueError`` naming it) and
returns a :class:`Setup`: the reference trajectory, the static trainer settings
and the numeric parameters of one run. :func:`batch` expands a setup over its
hyperparameter grid and seeds into the leading run axis the trainer maps over.
No DictConfig enters jit.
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

from aquajax import discretise, env, forcing, growth, reference, rewards, train
from aquajax.baselines import control, farm, suite

# Warnings of resolve() (values accepted under system.allow_out_of_range, a tank's ignored forcing
# temperature, a reference above discretise.w_max): one line each, on the "aquajax.config" logger.
log = logging.getLogger(__name__)

# Grid keys that are numeric pytree leaves (one compilation for the whole grid).
GRID_KEYS = {
    "agent.alpha": ("agent", "alpha"),
    "agent.gamma": ("agent", "gamma"),
    "agent.eps0": ("agent", "eps0"),
    "agent.t_eps": ("agent", "t_eps"),
    "agent.q_init": ("agent", "q_init"),
    "agent.q_init_max_feed": ("agent", "q_init_max_feed"),
    "train.stop_patience": ("agent", "stop_patience"),
    "reward.lam": ("env", "lam"),
    "reward.kind": ("env", "reward_weights"),  # values are reward names: l2, l2_l1, l1
    "system.step_days": ("env", "step_days"),
    # and "growth.<field>" for every GrowthParams field, e.g. growth.rho (disturbed coefficients)
}


def _is_grid_key(key: str) -> bool:
    return key in GRID_KEYS or (key.startswith("growth.") and key[7:] in growth.GrowthParams._fields)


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
    baselines: suite.Options = suite.Options()  # baselines evaluated after training, and their settings
    stocking: int = 1000  # fish per cage or tank (system.stocking), a whole number >= 1
    train_disturbance: Any = None  # disturbance.Scenario each env of a run draws its cage from, or None
    train_disturbance_seed: int = 0  # seed of those draws (seed i of the batch: fold_in(key, i))


def conf_dir() -> Path:
    """The project's ``conf/`` directory (next to the package in an editable install)."""
    path = Path(__file__).resolve().parent.parent / "conf"
    if not (path / "config.yaml").is_file():
        raise RuntimeError(f"aquajax configuration not found at {path}; install with 'pip install -e .'")
    return path


def compose(overrides: Sequence[str] = ()) -> Any:
    """The configuration ``aquajax-train`` would use with these overrides (a DictConfig)."""
    from hydra import compose as hydra_compose
    from hydra import initialize_config_dir

    with initialize_config_dir(config_dir=str(conf_dir()), version_base="1.3"):
        return hydra_compose(config_name="config", overrides=list(overrides))


def _to_dict(cfg: Any) -> dict:
    """Plain nested dicts and lists from a DictConfig or a mapping."""
    from omegaconf import DictConfig, OmegaConf

    if isinstance(cfg, DictConfig):
        return OmegaConf.to_container(cfg, resolve=True)
    return dict(cfg)


def _number(section: str, key: str, value: Any, integer: bool = False) -> float | int:
    name = f"{section}.{key}" if section else key
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ValueError(f"{name}={value!r} must be a number")
    if not math.isfinite(value):
        raise ValueError(f"{name}={value!r} must be finite")
    if integer:
        if float(value) != int(value):
            raise ValueError(f"{name}={value!r} must be a whole number")
        return int(value)
    return float(value)


def _flag(section: str, key: str, value: Any) -> bool:
    if not isinstance(value, bool):
        raise ValueError(f"{section}.{key}={value!r} must be true or false")
    return value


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
    ref = cfg.get("reference", {}) or {}
    if ref.get("path"):
        return reference.load_csv(input_path(ref["path"]))
    first = _number("reference", "first_day", ref.get("first_day", 1), integer=True)
    last = _number("reference", "last_day", ref.get("last_day", 336), integer=True)
    return reference.thailand(first, last)


def _environment(sysc: dict, rewardc: dict, g: growth.GrowthParams, ref: reference.Reference):
    """The env's static config and numeric parameters from the system and reward sections."""
    horizon = ref.n_steps
    kind = sysc["kind"]
    if kind not in env.SYSTEMS:
        raise ValueError(f"system.kind={kind!r} is unknown; allowed: {list(env.SYSTEMS)}")
    n_feed = _number("system", "n_feed", sysc["n_feed"], integer=True)
    feeds = env.feed_grid(n_feed, _number("system", "feed_min", sysc["feed_min"]),
                          _number("system", "feed_max", sysc["feed_max"]))
    if kind == "tank":
        n_temp = _number("system", "n_temp", sysc["n_temp"], integer=True)
        temps = env.temperature_grid(
            n_temp, _number("system", "temp_min", sysc["temp_min"]),
            _number("system", "temp_max", sysc["temp_max"]), g,
        )
    else:
        n_temp, temps = 1, None
    if sysc.get("forcing_path"):
        path = input_path(sysc["forcing_path"])
        water = forcing.load_csv(path, int(ref.day[0]), horizon + 1, temperature=kind == "cage")
        columns = forcing.columns(path)
        if kind == "tank" and "temperature" in columns:
            used = ", ".join(f"{c} from its {c} column" if c in columns else f"{c} the non-limiting {d:g} mg/l"
                             for c, d in (("DO", forcing.DEFAULT_DO), ("UIA", forcing.DEFAULT_UIA)))
            log.warning(f"system.forcing_path {path!r}: its temperature column is ignored for a tank (the "
                        f"temperature is an action, within system.temp_min..temp_max); water used: {used}")
    else:
        water = forcing.constant(
            horizon + 1,
            T=_number("system", "temperature", sysc["temperature"]),
            DO=_number("system", "DO", sysc["DO"]),
            UIA=_number("system", "UIA", sysc["UIA"]),
        )
    env_cfg = env.EnvConfig(
        system=kind, n_feed=n_feed, n_temp=n_temp, horizon=horizon,
        reward_timing=rewardc.get("timing", "current"),
        substeps=_number("system", "substeps", sysc.get("substeps", 1), integer=True),
        integrator=sysc.get("integrator", "euler"),
    )
    env.check_config(env_cfg)
    env_params = env.make_params(
        g, ref.weight, water, feeds, temps, reward=rewardc["kind"],
        lam=_number("reward", "lam", rewardc["lam"]),
        step_days=_number("system", "step_days", sysc.get("step_days", 1.0)),
    )
    return env_cfg, env_params


def _water_problems(sysc: Mapping, water: forcing.Forcing, g: growth.GrowthParams,
                    days: np.ndarray) -> list[str]:
    """One line per water condition outside the growth model's valid domain under ``g``.

    A cage's temperature must lie in [Tmin, Tmax] (a tank's is an action, checked on its grid);
    DO must be > DOmin (at or below it sigma = 0: no growth) and UIA < UIAmax (at or above it
    v = 0), checked where the model applies them (``apply_do_uia`` = 1; the authors_code preset
    ignores both). ``system.temperature/DO/UIA`` are named by their key, a forcing file's values by
    the file, column and first culture day out of range.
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
        bad = (T < f32(g.Tmin)) | (T > f32(g.Tmax))
        if bad.any():
            problems.append(f"{where('temperature', 'C', T, bad)} is outside the growth preset's "
                            f"[Tmin, Tmax] = [{g.Tmin:g}, {g.Tmax:g}] C")
    if g.apply_do_uia > 0:
        DO, UIA = np.asarray(water.DO, f32), np.asarray(water.UIA, f32)
        bad = DO <= f32(g.DOmin)
        if bad.any():
            problems.append(f"{where('DO', 'mg/l', DO, bad)} must be > the growth preset's DOmin = "
                            f"{g.DOmin:g} mg/l (at or below it growth stops: sigma = 0)")
        bad = UIA >= f32(g.UIAmax)
        if bad.any():
            problems.append(f"{where('UIA', 'mg/l', UIA, bad)} must be < the growth preset's UIAmax = "
                            f"{g.UIAmax:g} mg/l (at or above it growth stops: v = 0)")
    return problems


def _baselines(cfg: Mapping) -> suite.Options:
    """Baseline names (``baselines``) and settings (``baseline_options``), validated."""
    names = cfg.get("baselines", list(suite.NAMES))
    if names is None:
        names = []
    if isinstance(names, str) or not isinstance(names, (list, tuple)):
        raise ValueError(f"baselines={names!r} must be a list, e.g. [oracle, dp] or [] for none")
    o = cfg.get("baseline_options") or {}
    d = suite.Options()

    def num(key, default, integer=False):
        return _number("baseline_options", key, o.get(key, default), integer=integer)

    fine_range = o.get("fine_range", d.fine_range)
    if not isinstance(fine_range, (list, tuple)) or len(fine_range) != 2:
        raise ValueError(f"baseline_options.fine_range={fine_range!r} must be a pair [low, high]")
    upper, percent = o.get("farm_upper_g"), o.get("farm_percent")
    upper = farm.CHART_UPPER_G if upper is None else upper
    percent = farm.CHART_PERCENT if percent is None else percent
    upper, percent = farm.check_table(upper, percent)
    temperature = o.get("tank_temperature")
    options = suite.Options(
        names=tuple(str(n) for n in names),
        solver=control.SolverOptions(num("max_iter", d.solver.max_iter, True), num("tol", d.solver.tol),
                                     num("restarts", d.solver.restarts, True)),
        mpc_window=num("mpc_window", d.mpc_window, True),
        mpc_solver=control.SolverOptions(num("mpc_max_iter", d.mpc_solver.max_iter, True),
                                         num("mpc_tol", d.mpc_solver.tol), 1),
        dp_weights_per_bin=num("dp_weights_per_bin", d.dp_weights_per_bin, True),
        dp_tol=num("dp_tol", d.dp_tol),
        search_sweeps=num("search_sweeps", d.search_sweeps, True),
        fine_dw=num("fine_dw", d.fine_dw),
        fine_range=tuple(_number("baseline_options", "fine_range", float(x)) for x in fine_range),
        farm_upper_g=tuple(float(x) for x in upper),
        farm_percent=tuple(float(x) for x in percent),
        tank_temperature=None if temperature is None else _number("baseline_options", "tank_temperature",
                                                                   temperature),
    )
    suite.check_options(options)
    return options


def _training_scenario(cfg: Mapping):
    """The scenario each env's cage is drawn from (the ``disturbance`` section) when
    ``train.disturbance`` is true, else None."""
    from aquajax import disturbance

    flag = (cfg.get("train") or {}).get("disturbance")
    if flag is None or not _flag("train", "disturbance", flag):  # None: a run directory of an older aquajax
        return None
    return disturbance.from_config(cfg.get("disturbance"))


def resolve(cfg: Any) -> Setup:
    """Typed, validated settings from a configuration (DictConfig or nested dict)."""
    cfg = _to_dict(cfg)
    agentc, disc, trainc, rewardc = (cfg[k] for k in ("agent", "discretise", "train", "reward"))
    g = growth.preset(cfg["growth"]["preset"], **(cfg["growth"].get("overrides") or {}))
    ref = load_reference(cfg)
    horizon = ref.n_steps
    env_cfg, env_params = _environment(cfg["system"], rewardc, g, ref)

    sysc = cfg["system"]
    allow_out_of_range = _flag("system", "allow_out_of_range", sysc.get("allow_out_of_range", False))
    stocking = _number("system", "stocking", sysc.get("stocking", 1000), integer=True)
    if stocking < 1:
        raise ValueError(f"system.stocking={stocking} must be a whole number >= 1 (fish per cage or tank)")

    w_min = ref.w0 if disc.get("w_min") is None else _number("discretise", "w_min", disc["w_min"])
    w_max = _number("discretise", "w_max", disc["w_max"])
    grid = discretise.make(
        _number("discretise", "dw", disc["dw"]),
        _number("discretise", "dt", disc["dt"], integer=True),
        w_min, w_max, horizon,
    )
    if float(np.max(ref.weight)) > w_max:
        top = grid.w_min + (grid.n_wbins - 1) * grid.dw
        log.warning(f"reference reaches {float(np.max(ref.weight)):.1f} g above discretise.w_max={w_max:g} g: "
                    f"fish above {top:.1f} g share the top weight bin")

    episode_end = trainc.get("episode_end", "fixed")
    max_steps = trainc.get("max_steps")
    max_steps = horizon if max_steps is None else _number("train", "max_steps", max_steps, integer=True)
    patience = _number("train", "stop_patience", trainc.get("stop_patience", 1), integer=True)
    if patience < 0:
        raise ValueError(f"train.stop_patience={patience} must be >= 0")
    per_state = trainc.get("stop_patience_per_state")
    if per_state is not None:
        patience = math.ceil(_number("train", "stop_patience_per_state", per_state) * grid.n_states)
    static = train.TrainStatic(
        env=env_cfg, grid=grid,
        n_envs=_number("train", "envs_per_run", trainc.get("envs_per_run", 1), integer=True),
        episodes=_number("train", "episodes", trainc["episodes"], integer=True),
        chunk=_number("train", "chunk", trainc.get("chunk", 250), integer=True),
        episode_end=episode_end, max_steps=max_steps, stop_on=trainc.get("stop_on", "table"),
        per_env_systems=trainc.get("disturbance", False) is True,
    )
    static = static._replace(chunk=min(static.chunk, static.episodes))
    train.check_static(static)

    agent = train.AgentParams(
        **{k: jnp.float32(_number("agent", k, agentc[k])) for k in train.AgentParams._fields
           if k != "stop_patience"},
        stop_patience=jnp.float32(patience),
    )
    train.check_agent(agent)

    grid_cfg = {str(k): v for k, v in (cfg.get("grid") or {}).items()}
    for key, values in grid_cfg.items():
        if not _is_grid_key(key):
            raise ValueError(
                f"grid key {key!r} is not a numeric hyperparameter; allowed: {sorted(GRID_KEYS)} or growth.<field>"
            )
        if not isinstance(values, (list, tuple)) or not values:
            raise ValueError(f"grid.{key}={values!r} must be a non-empty list")
        if key == "reward.kind":
            for v in values:
                rewards.weights(v)  # raises on an unknown name
            grid_cfg[key] = [str(v) for v in values]
        else:
            grid_cfg[key] = [float(_number("grid", key, v)) for v in values]
    seeds = _number("train", "seeds", trainc.get("seeds", 1), integer=True)
    if seeds < 1:
        raise ValueError(f"train.seeds={seeds} must be >= 1")
    setup = Setup(
        experiment=cfg.get("experiment"), mdp=cfg.get("mdp_name"), reward=rewardc["kind"], reference=ref,
        static=static, params=train.TrainParams(env_params, agent), grid=grid_cfg, seeds=seeds,
        seed=_number("", "seed", cfg.get("seed", 0), integer=True),
        harvest_at_last_bins=_flag("evaluate", "harvest_at_last_bins",
                                   (cfg.get("evaluate") or {}).get("harvest_at_last_bins", False)),
        baselines=_baselines(cfg),
        stocking=stocking,
        train_disturbance=_training_scenario(cfg),
        train_disturbance_seed=_number("train", "disturbance_seed", trainc.get("disturbance_seed", 0), integer=True),
    )
    out_of_range = {}  # message -> None, in order (a grid over growth.* may repeat one)
    for point in grid_points(setup):  # validate every grid point before compiling
        p = apply_point(setup.params, point)
        train.check_agent(p.agent)
        growth.validate(growth.GrowthParams(*(float(x) for x in p.env.growth)))
        if not float(p.env.lam) >= 0:
            raise ValueError(f"reward.lam={float(p.env.lam)} must be >= 0")
        if not float(p.env.step_days) > 0:
            raise ValueError(f"system.step_days={float(p.env.step_days)} must be > 0")
        coefficients = {k[7:]: float(v) for k, v in point.items() if k.startswith("growth.")}
        at = (" (grid point " + ", ".join(f"growth.{k}={v:g}" for k, v in coefficients.items()) + ")"
              if coefficients else "")
        for problem in _water_problems(sysc, env_params.forcing, g._replace(**coefficients), ref.day):
            out_of_range[problem + at] = None
    for problem in out_of_range:
        if not allow_out_of_range:
            raise ValueError(f"{problem}; set system.allow_out_of_range=true to run it anyway")
        log.warning(f"{problem}; accepted (system.allow_out_of_range=true)")
    return setup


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
        leaf = rewards.weights(value) if key == "reward.kind" else np.float32(value)
        part = getattr(params, group)
        params = params._replace(**{group: part._replace(**{field: jnp.asarray(leaf)})})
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
    return stacked, keys, points


def training_systems(setup: Setup, nominal: env.EnvParams, n_points: int) -> env.EnvParams:
    """Each env's own disturbed system, leaves (R, E, ...): seed i draws its E cages from
    ``fold_in(PRNGKey(train_disturbance_seed), i)``, the same cages at every grid point."""
    from aquajax import disturbance

    base = jax.random.PRNGKey(setup.train_disturbance_seed)
    keys = jnp.tile(jax.vmap(lambda i: jax.random.fold_in(base, i))(jnp.arange(setup.seeds)), (n_points, 1))
    draw = jax.jit(jax.vmap(lambda k, p: disturbance.draw(k, p, setup.train_disturbance, setup.static.n_envs,
                                                        setup.static.env.system)))
    return draw(keys, nominal)


def fingerprint(setup: Setup) -> str:
    """Hash of everything that decides a run's results: its settings, grid and seeds."""
    from aquajax import checkpoint

    return checkpoint.fingerprint({"settings": describe(setup), "grid": setup.grid,
                                   "reference": np.asarray(setup.reference.weight).round(6).tolist()})


def _as_given(x) -> float:
    """A float32 leaf as the shortest decimal that rounds to it (0.1, not 0.10000000149011612)."""
    return float(np.format_float_positional(np.float32(x), unique=True, trim="-"))


def describe(setup: Setup) -> dict[str, Any]:
    """A JSON-ready summary of the resolved settings (for outputs and reports)."""
    s = setup.static
    return {
        "experiment": setup.experiment, "mdp": setup.mdp,
        "system": s.env.system, "reward": setup.reward, "reward_timing": s.env.reward_timing,
        "n_actions": s.env.n_actions, "horizon_steps": s.env.horizon,
        "n_states": s.grid.n_states, "n_wbins": s.grid.n_wbins, "n_tbins": s.grid.n_tbins,
        "dw": s.grid.dw, "dt": s.grid.dt, "envs_per_run": s.n_envs, "episodes": s.episodes,
        "episode_end": s.episode_end, "max_steps": s.max_steps, "stop_on": s.stop_on,
        "seeds": setup.seeds, "seed": setup.seed, "reference": setup.reference.name,
        "harvest_at_last_bins": setup.harvest_at_last_bins,
        "baselines": list(setup.baselines.names),
        "train_disturbance": None if setup.train_disturbance is None else dict(
            setup.train_disturbance._asdict(), seed=setup.train_disturbance_seed), "stocking": setup.stocking,
        "agent": {k: _as_given(v) for k, v in setup.params.agent._asdict().items()},
        "lam": _as_given(setup.params.env.lam), "step_days": _as_given(setup.params.env.step_days),
        "growth": {k: _as_given(v) for k, v in setup.params.env.growth._asdict().items()},
        "feed_levels": np.asarray(setup.params.env.feed_levels).round(6).tolist(),
        "temperatures": np.asarray(setup.params.env.temperatures).round(6).tolist(),
    }
