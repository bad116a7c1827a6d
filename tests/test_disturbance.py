"""Disturbance scenarios (aquajax.sim.disturbance): reproducible, bounded, of the stated size."""

import functools

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from aquajax import config
from aquajax.sim import disturbance, env, forcing, growth, reference

P = growth.preset("thailand")
REF = reference.thailand()
D = len(REF.weight)
N = 4096
DRAW = jax.jit(disturbance.draw, static_argnames=("scenario", "n", "system"))
KEY = jax.random.PRNGKey(0)


def _params(system="cage", n_forcing=D):
    if system == "tank":
        temps = env.temperature_grid(4, 29.6, 30.7, P)
        return env.make_params(P, REF.weight, forcing.constant(n_forcing), env.feed_grid(5), temps)
    return env.make_params(P, REF.weight, forcing.constant(n_forcing), env.feed_grid(6))


CAGE = _params("cage")
TANK = _params("tank")


@functools.cache
def _scenario(name):
    return disturbance.from_config(config.compose([f"disturbance={name}"]).disturbance)


def _only(**values):
    return disturbance.NONE._replace(**({"name": "test"} | values))


def _leaves(p):
    return jax.tree_util.tree_leaves_with_path(p)


def _disturbed_leaves(p):
    return {"T": p.forcing.T, "DO": p.forcing.DO, "UIA": p.forcing.UIA, "h": p.growth.h,
            "kmin": p.growth.kmin, "w0": p.w0}


def test_same_key_identical_other_key_different():
    s = _scenario("all")
    a, b = DRAW(KEY, CAGE, s, 64, "cage"), DRAW(KEY, CAGE, s, 64, "cage")
    for (path, x), (_, y) in zip(_leaves(a), _leaves(b), strict=True):
        assert np.array_equal(np.asarray(x), np.asarray(y)), path
    c = DRAW(jax.random.PRNGKey(1), CAGE, s, 64, "cage")
    for name, x in _disturbed_leaves(a).items():
        assert not np.array_equal(np.asarray(x), np.asarray(_disturbed_leaves(c)[name])), name
    assert np.array_equal(np.asarray(a.w_ref), np.asarray(c.w_ref))  # the target stays nominal


@pytest.mark.parametrize("system", ["cage", "tank"])
def test_none_is_the_nominal_params_bit_for_bit(system):
    params = CAGE if system == "cage" else TANK
    for scenario in (_scenario("none"), disturbance.from_config(None)):
        out = DRAW(KEY, params, scenario, 64, system)
        for (path, x), (_, x0) in zip(_leaves(out), _leaves(params), strict=True):
            x, x0 = np.asarray(x), np.asarray(x0)
            assert x.shape == (64, *x0.shape) and x.dtype == x0.dtype, path
            assert np.array_equal(x, np.broadcast_to(x0, x.shape)), path
    eager = disturbance.draw(KEY, params, disturbance.NONE, 3, system)
    assert np.array_equal(np.asarray(eager.forcing.T), np.broadcast_to(np.asarray(params.forcing.T), (3, D)))


EXTREME = _only(temperature_offset_sd=5.0, temperature_ar1_sd=5.0, temperature_ar1_rho=0.9, seasonal_amplitude=15.0,
                seasonal_phase_day=-1.0, do_events=8.0, do_event_days=30, do_low=0.0, do_high=0.5,
                uia_events=8.0, uia_event_days=30, uia_low=1.0, uia_high=5.0, h_rel_sd=1.0, kmin_rel_sd=1.0,
                stocking_rel_sd=1.0)


@pytest.mark.parametrize("system", ["cage", "tank"])
@pytest.mark.parametrize("name", [  # a compilation each (2-8 s): `all`, every kind at once, in make test
    *(n if n == "all" else pytest.param(n, marks=pytest.mark.slow) for n in disturbance.NAMES),
    pytest.param("extreme", marks=pytest.mark.slow)])
def test_draws_respect_their_bounds(name, system):
    s = EXTREME if name == "extreme" else _scenario(name)
    params = CAGE if system == "cage" else TANK
    out = DRAW(KEY, params, s, N, system)
    f32 = np.float32
    for path, x in _leaves(out):
        assert np.asarray(x).shape[0] == N and np.all(np.isfinite(np.asarray(x))), path
    T, DO, UIA = (np.asarray(x) for x in out.forcing)
    if system == "cage":
        assert T.min() >= f32(P.Tmin) and T.max() <= f32(P.Tmax)
        if name == "extreme":  # clipping engaged, not NaN
            assert (T == f32(P.Tmin)).any() and (T == f32(P.Tmax)).any()
    else:
        assert np.array_equal(T, np.broadcast_to(np.asarray(params.forcing.T), T.shape))
    assert DO.min() >= 0 and UIA.min() >= 0
    assert np.all(DO <= forcing.DEFAULT_DO) and np.all(UIA >= forcing.DEFAULT_UIA)  # episodes never help
    assert np.all(np.asarray(out.growth.h) > 0) and np.all(np.asarray(out.growth.kmin) > 0)
    assert np.all(np.asarray(out.w0) >= f32(P.w_floor))
    assert np.array_equal(np.asarray(out.w_ref), np.broadcast_to(np.asarray(params.w_ref), (N, D)))
    for field in ("m", "n", "Tmin", "Tmax", "DOmin", "UIAmax", "w_floor"):
        assert np.all(np.asarray(getattr(out.growth, field)) == f32(getattr(P, field)))


def test_coefficient_and_stocking_spread():
    s = _only(h_rel_sd=0.1, kmin_rel_sd=0.1, stocking_rel_sd=0.2)
    out = DRAW(KEY, CAGE, s, N, "cage")
    for x, nominal, sd in ((out.growth.h, P.h, 0.1), (out.growth.kmin, P.kmin, 0.1), (out.w0, REF.w0, 0.2)):
        factor = np.asarray(x, np.float64) / np.float32(nominal)
        assert np.std(np.log(factor)) == pytest.approx(sd, rel=0.1)
        assert np.mean(factor) == pytest.approx(1.0, abs=0.02)  # mean-1 lognormal
    # h and kmin are independent of each other
    assert abs(np.corrcoef(np.log(np.asarray(out.growth.h)), np.log(np.asarray(out.growth.kmin)))[0, 1]) < 0.06


def test_temperature_offset_and_ar1():
    nominal = np.asarray(CAGE.forcing.T)
    offset = np.asarray(DRAW(KEY, CAGE, _only(temperature_offset_sd=0.5), N, "cage").forcing.T) - nominal
    assert np.allclose(offset, offset[:, :1], atol=1e-5)  # one constant per cage
    assert np.std(offset[:, 0]) == pytest.approx(0.5, rel=0.1)
    s = _only(temperature_ar1_sd=0.5, temperature_ar1_rho=0.8)
    x = np.asarray(DRAW(KEY, CAGE, s, N, "cage").forcing.T, np.float64) - nominal
    assert np.std(x[:, 0]) == pytest.approx(0.5, rel=0.1)  # stationary from day 0
    assert np.std(x[:, -1]) == pytest.approx(0.5, rel=0.1)
    lag1 = np.mean(x[:, 1:] * x[:, :-1]) / np.mean(x**2)
    assert lag1 == pytest.approx(0.8, abs=0.02)
    lag2 = np.mean(x[:, 2:] * x[:, :-2]) / np.mean(x**2)
    assert lag2 == pytest.approx(0.64, abs=0.03)


def test_seasonal_swing():
    nominal = np.asarray(CAGE.forcing.T)
    fixed = np.asarray(DRAW(KEY, CAGE, _only(seasonal_amplitude=1.5, seasonal_phase_day=100.0), 4, "cage").forcing.T)
    day = np.arange(D)
    assert np.allclose(fixed - nominal, 1.5 * np.cos(2 * np.pi * (day - 100) / 365), atol=1e-4)
    assert np.argmax(fixed[0]) == 100
    drawn = np.asarray(DRAW(KEY, CAGE, _only(seasonal_amplitude=1.5, seasonal_phase_day=-1.0), N, "cage").forcing.T)
    peaks = np.argmax(drawn, axis=1)
    assert len(np.unique(peaks)) > 200  # a phase per cage
    assert abs(np.mean(drawn - nominal)) < 0.05  # uniform phase: no mean shift


def _expected_covered_days(rate, length, n_days):
    starts_covering = np.minimum(np.arange(n_days), length - 1) + 1
    return float(np.sum(1 - np.exp(-rate * starts_covering / n_days)))


def test_oxygen_and_ammonia_episodes():
    s = _scenario("all")
    out = DRAW(KEY, CAGE, s, N, "cage")
    DO, UIA = np.asarray(out.forcing.DO), np.asarray(out.forcing.UIA)
    low = DO < np.float32(P.DOcrit)
    expected = _expected_covered_days(3.0, 3, D)  # ~ 8.9 days per cage
    assert low.sum(axis=1).mean() == pytest.approx(expected, rel=0.05)
    assert np.all((DO[low] >= np.float32(0.3)) & (DO[low] <= np.float32(1.0)))
    assert np.all(DO[~low] == np.float32(forcing.DEFAULT_DO))  # untouched days are nominal
    assert 0.03 < np.mean(low.sum(axis=1) == 0) < 0.08  # P(no episode) = exp(-3) = 0.05
    high = UIA > 0
    assert high.sum(axis=1).mean() == pytest.approx(expected, rel=0.05)
    assert np.all((UIA[high] >= np.float32(0.06)) & (UIA[high] <= np.float32(0.7)))
    # longer episodes
    long = DRAW(KEY, CAGE, _only(do_events=2.0, do_event_days=10, do_low=0.3, do_high=0.9), N, "cage")
    days = (np.asarray(long.forcing.DO) < np.float32(P.DOcrit)).sum(axis=1)
    assert days.mean() == pytest.approx(_expected_covered_days(2.0, 10, D), rel=0.05)
    # growth under an episode: sigma(DO) in [0, 1], no NaN
    sig = np.asarray(growth.sigma(out.forcing.DO, P))
    assert np.all(np.isfinite(sig)) and sig.min() >= 0 and sig.max() <= 1


@pytest.mark.slow  # five draws compiled (about 15 s): make test-all
def test_tank_ignores_temperature_and_short_forcing_is_extended():
    s = _scenario("all")
    tank = DRAW(KEY, TANK, s, 64, "tank")
    cage = DRAW(KEY, CAGE, s, 64, "cage")
    assert np.array_equal(np.asarray(tank.forcing.T), np.broadcast_to(np.asarray(TANK.forcing.T), (64, D)))
    for name in ("DO", "UIA", "h", "kmin", "w0"):  # the other kinds draw as for cages
        assert np.array_equal(np.asarray(_disturbed_leaves(tank)[name]), np.asarray(_disturbed_leaves(cage)[name]))
    only_temperature = DRAW(KEY, TANK, _scenario("temperature"), 8, "tank")
    for (path, x), (_, x0) in zip(_leaves(only_temperature), _leaves(TANK), strict=True):
        assert np.array_equal(np.asarray(x), np.broadcast_to(np.asarray(x0), np.shape(x))), path
    short = _params("tank", n_forcing=1)  # forcing.constant(1): its value holds all period
    out = DRAW(KEY, short, _scenario("oxygen"), 64, "tank")
    assert out.forcing.DO.shape == (64, D) and out.forcing.T.shape == (64, D)
    assert np.array_equal(np.asarray(out.forcing.DO), np.asarray(DRAW(KEY, TANK, _scenario("oxygen"), 64, "tank")
                                                                .forcing.DO))
    assert DRAW(KEY, short, _scenario("coefficients"), 4, "tank").forcing.DO.shape == (4, 1)


@pytest.mark.slow  # four draws compiled (about 20 s): make test-all
def test_kinds_draw_independently_and_cages_do_not_depend_on_n():
    s = _scenario("all")
    full = DRAW(KEY, CAGE, s, 64, "cage")
    partial = DRAW(KEY, CAGE, s._replace(temperature_offset_sd=0.0, temperature_ar1_sd=0.0, h_rel_sd=0.0), 64, "cage")
    for name in ("DO", "UIA", "kmin", "w0"):
        assert np.array_equal(np.asarray(_disturbed_leaves(full)[name]), np.asarray(_disturbed_leaves(partial)[name]))
    bigger = DRAW(KEY, CAGE, s._replace(h_rel_sd=0.3), 64, "cage")  # h's size leaves the others alone
    assert np.array_equal(np.asarray(bigger.forcing.T), np.asarray(full.forcing.T))
    few = DRAW(KEY, CAGE, s, 8, "cage")
    for (path, x), (_, y) in zip(_leaves(few), _leaves(full), strict=True):
        assert np.array_equal(np.asarray(x), np.asarray(y)[:8]), path


@pytest.mark.slow  # two draws compiled (about 9 s): make test-all
def test_traced_scenario_numbers_under_jit():
    s = _scenario("all")

    @jax.jit
    def traced(key, numbers):
        return disturbance.draw(key, CAGE, disturbance.Scenario("traced", *numbers), 64, "cage")

    numbers = tuple(jnp.float32(x) for x in s[1:])
    a, b = traced(KEY, numbers), DRAW(KEY, CAGE, s, 64, "cage")
    for (path, x), (_, y) in zip(_leaves(a), _leaves(b), strict=True):
        assert np.allclose(np.asarray(x), np.asarray(y), rtol=1e-5, atol=1e-6), path
    none = traced(KEY, tuple(jnp.float32(x) for x in disturbance.NONE[1:]))
    for (path, x), (_, x0) in zip(_leaves(none), _leaves(CAGE), strict=True):
        assert np.array_equal(np.asarray(x), np.broadcast_to(np.asarray(x0), np.shape(x))), path


@pytest.mark.parametrize(
    "section, match",
    [
        ({"h_rel_sd": -0.1}, r"disturbance\.h_rel_sd=-0\.1 is outside the allowed range \[0, 1\]"),
        ({"temperature_offset_sd": -1}, r"disturbance\.temperature_offset_sd=-1 .*\[0, 5\]"),
        ({"temperature_ar1_rho": 1.0}, r"disturbance\.temperature_ar1_rho=1\.0 .*\[0, 1\)"),
        ({"do_low": 1.0, "do_high": 0.3}, r"disturbance\.do_low=1 must be <= disturbance\.do_high=0\.3"),
        ({"uia_low": 0.7, "uia_high": 0.06}, r"disturbance\.uia_low=0\.7 must be <="),
        ({"do_low": -0.1}, r"disturbance\.do_low=-0\.1 .*\[0, inf\)"),
        ({"do_events": 9.0}, r"disturbance\.do_events=9\.0 .*\[0, 8\]"),
        ({"do_event_days": 2.5}, r"disturbance\.do_event_days=2\.5 must be a whole number"),
        ({"do_events": 1.0, "do_event_days": 0}, r"disturbance\.do_event_days=0 must be >= 1"),
        ({"seasonal_phase_day": 400.0}, r"disturbance\.seasonal_phase_day=400\.0 .*\(-inf, 365\)"),
        ({"stocking_rel_sd": "big"}, r"disturbance\.stocking_rel_sd='big' must be a number"),
        ({"kmin_rel_sd": True}, r"disturbance\.kmin_rel_sd=True must be a number"),
        ({"kmin_rel_sd": float("nan")}, r"disturbance\.kmin_rel_sd=nan must be finite"),
        ({"h_sd": 0.1}, r"unknown disturbance key\(s\) \['h_sd'\]; allowed: \['name', "),
    ],
)
def test_from_config_rejects_bad_values(section, match):
    with pytest.raises(ValueError, match=match) as err:
        disturbance.from_config(section)
    assert "\n" not in str(err.value)


def test_draw_rejects_bad_arguments():
    for kwargs, match in (
        (dict(system="pond"), "unknown system 'pond'"),
        (dict(n=0), "n=0 must be a whole number >= 1"),
        (dict(scenario=_only(temperature_ar1_rho=1.5)), r"temperature_ar1_rho=1\.5"),
    ):
        args = dict(key=KEY, params=CAGE, scenario=disturbance.NONE, n=4, system="cage") | kwargs
        with pytest.raises(ValueError, match=match):
            disturbance.draw(**args)


@pytest.mark.slow  # about 12 s: make test-all
def test_every_name_composes_and_resolves():
    assert set(disturbance.NAMES) == {p.stem for p in (config.conf_dir() / "disturbance").glob("*.yaml")}
    for name in disturbance.NAMES:
        cfg = config.compose([f"disturbance={name}"])
        assert set(cfg.disturbance) == set(disturbance.Scenario._fields)
        s = disturbance.from_config(cfg.disturbance)
        assert s.name == name and s == _scenario(name)
    assert config.compose([]).disturbance.name == "none"
    assert disturbance.from_config(config.compose([]).disturbance) == disturbance.NONE
    assert disturbance.from_config({"name": "mine", "h_rel_sd": 0.05}) == _only(name="mine", h_rel_sd=0.05)
    all_ = _scenario("all")  # all = each kind's own file together
    for name in ("temperature", "oxygen", "ammonia", "coefficients", "stocking"):
        for field, value in _scenario(name)._asdict().items():
            if field != "name" and value != disturbance.NONE._asdict()[field]:
                assert getattr(all_, field) == value, (name, field)
    setup = config.resolve(config.compose(["disturbance=all", "system=tank"]))
    out = DRAW(KEY, setup.params.env, all_, 16, setup.static.env.system)
    assert out.forcing.DO.shape == (16, setup.static.env.horizon + 1)


def test_jit_at_4096_cages():
    out = DRAW(jax.random.PRNGKey(3), CAGE, _scenario("all"), N, "cage")
    jax.block_until_ready(out)
    assert all(np.shape(x)[0] == N for x in jax.tree_util.tree_leaves(out))
