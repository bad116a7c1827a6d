"""The Wisconsin bioenergetics model against the published equations, the growth-model registry
(a third model is one module), and every baseline on a bioenergetics preset."""

import math
import types
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from aquajax import config
from aquajax.experiment import pipeline
from aquajax.farm import calibrate, farmsim, records
from aquajax.sim import bioenergetics, disturbance, env, forcing, growth

FB4 = growth.preset("tilapia_fb4")


def _equation_2(T, TM, TO, Q):
    """Kitchell et al. (1977), written out again from the equations (plain floats)."""
    if T >= TM:
        return 0.0
    V = (TM - T) / (TM - TO)
    Z = math.log(Q) * (TM - TO)
    Y = math.log(Q) * (TM - TO + 2)
    X = Z**2 * (1 + (1 + 40 / Y) ** 0.5) ** 2 / 400
    return V**X * math.exp(X * (1 - V))


def _rate(w, f, T, p=FB4):
    """dw/dt (g/day) from Hanson et al. (1997) as Fish Bioenergetics 4.0 documents it."""
    C = p.CA * w**p.CB * f * _equation_2(T, p.CTM, p.CTO, p.CQ)
    R = p.RA * w**p.RB * _equation_2(T, p.RTM, p.RTO, p.RQ) * p.ACT
    F = p.FA * C
    U = p.UA * (C - F)
    S = p.SDA * (C - F)
    return w * (C * p.ED_food - R * 13560 - (F + U + S) * p.ED_food) / p.ED_fish


def test_the_published_tilapia_set_by_hand():
    """At 100 g, Cmax = 0.15 * 100^-0.36 = 0.0286 g/g/day (2.9 % of body weight); fc(25 C) = 0.810
    (V = 12/7, X = 1.202), fc(30 C) = 1 (CTO) and fc(37 C) = 0 (CTM); fr(30 C) = 0.720."""
    assert float(bioenergetics.cmax(jnp.float32(100.0), FB4)) == pytest.approx(0.028582, rel=1e-4)
    assert float(bioenergetics.fc(jnp.float32(25.0), FB4)) == pytest.approx(0.8101, abs=2e-4)
    assert float(bioenergetics.fc(jnp.float32(30.0), FB4)) == pytest.approx(1.0, abs=1e-6)
    assert float(bioenergetics.fc(jnp.float32(37.0), FB4)) == 0.0
    assert float(bioenergetics.fr(jnp.float32(30.0), FB4)) == pytest.approx(0.7204, abs=2e-4)


@pytest.mark.parametrize("T", [25.0, 30.0, 34.0])
@pytest.mark.parametrize("w", [10.0, 100.0])
def test_the_rate_is_the_published_equations(w, T):
    for f in (0.25, 1.0):
        got = float(growth.growth_rate(jnp.float32(w), jnp.float32(f), jnp.float32(T), jnp.float32(8.0),
                                       jnp.float32(0.0), FB4))
        assert got == pytest.approx(_rate(w, f, T), rel=2e-5)
    gain, loss = growth.affine_rate(jnp.float32(w), jnp.float32(T), jnp.float32(8.0), jnp.float32(0.0), FB4)
    assert float(gain - loss) == pytest.approx(_rate(w, 1.0, T), rel=2e-5)
    assert float(growth.daily_ration(jnp.float32(w), jnp.float32(0.5), FB4)) == pytest.approx(
        0.5 * 0.15 * w**-0.36 * w, rel=1e-5)


def test_a_broad_temperature_response_where_yang_has_none():
    """At 25 C the thailand preset's factor is about 7e-55; the bioenergetics fish still eat 81 %."""
    T, DO, UIA = jnp.float32(25.0), jnp.float32(8.0), jnp.float32(0.0)
    assert float(growth.water_factor(T, DO, UIA, growth.preset("thailand"))) < 1e-40
    assert float(growth.water_factor(T, DO, UIA, FB4)) == pytest.approx(0.81, abs=0.01)
    assert growth.temperature_range(FB4) == (15.0, 37.0)
    assert growth.temperature_range_text(FB4) == "[T_low, CTM] = [15, 37] C"


def test_overrides_are_the_models_own_coefficients():
    assert growth.preset("tilapia_fb4", ED_food=17000.0).ED_food == 17000.0
    with pytest.raises(ValueError, match=r"unknown growth parameter\(s\) \['h'\] for preset 'tilapia_fb4' "
                                         r"\(model bioenergetics\); allowed: \['CA'"):
        growth.preset("tilapia_fb4", h=1.0)
    with pytest.raises(ValueError, match="need T_low < CTO < CTM"):
        growth.preset("tilapia_fb4", CTO=40.0)


def test_a_disturbance_draws_the_models_consumption_and_maintenance():
    setup = config.resolve(config.compose(["growth=tilapia_fb4", "baselines=[]", "train.seeds=1"]))
    scenario = config.scenario("coefficients", {})
    plants = disturbance.draw(jax.random.PRNGKey(0), setup.params.env, scenario, 64, "cage")
    for name in growth.drawn(FB4):
        values = np.asarray(getattr(plants.growth, name))
        assert values.shape == (64,) and np.std(values) > 0, name
    assert np.all(np.asarray(plants.growth.CB) == np.float32(FB4.CB))  # the rest stays nominal


class _ToyParams(NamedTuple):
    rate: float  # g/day at f = 1
    w_floor: float


def _toy_model() -> types.ModuleType:
    """A third model in one module: growth of ``rate * f`` g a day at any temperature in [0, 40] C."""
    m = types.ModuleType("toy")
    m.NAME, m.Params, m.TEMPERATURE_RANGE, m.WATER_FACTOR, m.DRAWN = "toy", _ToyParams, ("0", "40"), "1", (
        "rate", "rate")
    m.PRESETS = {"toy_linear": dict(rate=2.0, w_floor=1e-3)}
    m.validate = lambda p: None
    m.temperature_range = lambda p: (0.0, 40.0)
    m.optimal_temperature = lambda p: 30.0
    m.oxygen_and_ammonia_limits = lambda p: None
    m.max_ration = lambda w, p: 0.05 * jnp.ones_like(w)
    m.dissolved_factors = lambda DO, UIA, p: (jnp.ones_like(DO), jnp.ones_like(UIA))
    m.water_factor = lambda T, DO, UIA, p: jnp.ones_like(T)
    m.affine_rate = lambda w, T, DO, UIA, p: (p.rate * jnp.ones_like(w), jnp.zeros_like(w))
    m.growth_rate = lambda w, f, T, DO, UIA, p: p.rate * f * jnp.ones_like(w)
    m.daily_ration = lambda w, f, p: 0.05 * f * w
    return m


@pytest.fixture
def toy():
    model = _toy_model()
    growth.register(model)
    yield model
    del growth.MODELS[model.NAME], growth._TYPES[model.Params]
    for name in model.PRESETS:
        del growth.PRESETS[name], growth.PRESET_MODELS[name]


def test_a_third_model_is_one_module_and_its_presets(toy):
    params = growth.preset("toy_linear")
    assert growth.model_of(params) is toy
    env_params = env.make_params(params, np.linspace(5.0, 50.0, 11), forcing.constant(11, T=29.7),
                                 np.array([0.5, 1.0]), lam=0.1)
    state = env.EnvState(w=jnp.float32(10.0), t=jnp.int32(0), feed=jnp.float32(0.0))
    cfg = env.EnvConfig(system="cage", n_feed=2, n_temp=1, horizon=10)
    _, nxt, _, _, info = env.step(None, state, jnp.int32(0), env_params, cfg)
    assert float(nxt.w) == pytest.approx(11.0)  # 10 g + 2 g/day * f = 0.5
    assert float(info.ration) == pytest.approx(0.05 * 0.5 * 10.0)
    with pytest.raises(ValueError, match="already registered"):
        growth.register(toy)


@pytest.mark.slow  # every baseline, MPC included (about 45 s): make test-all
def test_every_baseline_on_a_bioenergetics_preset():
    overrides = ["growth=tilapia_fb4", "reference.last_day=57", "discretise.w_max=80", "train.episodes=200",
                 "train.seeds=2", "train.chunk=100", "output.progress=false"]
    setup = config.resolve(config.compose(overrides))
    assert set(setup.baselines.names) >= {"oracle", "mpc", "dp", "dp_fine", "inverse", "feedback"}
    (result,), _ = pipeline.run(setup, progress=False)
    mape = {name: float(b.metrics["mape"]) for name, b in result.baselines.items()}
    assert all(np.isfinite(list(mape.values()))), mape
    assert mape["inverse"] < 1.0 and mape["oracle"] < 3.0 and mape["dp_fine"] < 3.0, mape  # 57 days: 0.26, 2.0
    assert np.all(np.isfinite(result.metrics["mape"]))


def test_calibration_recovers_the_bioenergetics_coefficients(tmp_path):
    """Records in grams fix what a gram eaten brings (ED_food) and maintenance (RA), the default fit."""
    truth = growth.preset("tilapia_fb4", ED_food=16000.0, RA=0.025)
    path = tmp_path / "records.csv"
    records.write(path, farmsim.simulated(truth, days=120, level=0.5, every=7, w0=10.0))
    found = calibrate.calibrate(path, calibrate.Options(preset="tilapia_fb4"))
    assert found["fit"] == ["ED_food", "RA"]
    assert found["coefficients"]["ED_food"]["used"] == pytest.approx(16000.0, rel=1e-3)
    assert found["coefficients"]["RA"]["used"] == pytest.approx(0.025, rel=1e-3)
    with pytest.raises(ValueError, match=r"fit=\['h'\]: fit at least one of \['ED_food'.*\(growth=tilapia_fb4, "
                                         r"model bioenergetics\)"):
        calibrate.calibrate(path, calibrate.Options(preset="tilapia_fb4", fit=("h",)))


def _at_24_c(tmp_path):
    """Records of fish whose consumption peaks at 28.5 C (the preset: 30 C), in water at 24 C."""
    path = tmp_path / "records.csv"
    rows = farmsim.simulated(growth.preset("tilapia_fb4", CTO=28.5), days=120, level=0.5, every=7, w0=10.0,
                             temperature=24.0)
    records.write(path, [dict(row, temperature=24.0) for row in rows])
    return path


def test_a_fitted_temperature_moves_less_than_half_the_narrowest_gap_of_its_chain():
    assert float(calibrate.temperature_reach(FB4, "CTO")) == pytest.approx(3.4993)  # T_low 15 < CTO 30 < CTM 37
    assert float(calibrate.temperature_reach(FB4, "RTM")) == pytest.approx(1.9996)  # RTO 37 < RTM 41
    assert float(calibrate.temperature_reach(FB4, "RA")) == 0.0  # no temperature: bounded by bounds=


@pytest.mark.slow  # two fits compiled (10-30 s): make test-all
def test_calibration_fits_the_temperature_functions_and_keeps_their_order(tmp_path):
    """CTO is recovered from fish in water at 24 C; CTO, CTM, RTO and RTM fitted together stay in
    their chains' order (T_low < CTO < CTM, RTO < RTM), so any fit is a valid parameter set."""
    path = _at_24_c(tmp_path)
    found = calibrate.calibrate(path, calibrate.Options(preset="tilapia_fb4", fit=("CTO",)))
    assert found["coefficients"]["CTO"]["used"] == pytest.approx(28.5, abs=0.02)
    names = ("ED_food", "CTO", "CTM", "RTO", "RTM")
    found = calibrate.calibrate(path, calibrate.Options(preset="tilapia_fb4", fit=names))
    used = {name: found["coefficients"][name]["used"] for name in names}
    growth.validate(growth.preset("tilapia_fb4", **used))  # what every other command checks
    for name in growth.fitted_temperatures(FB4):
        assert abs(used[name] - growth.PRESETS["tilapia_fb4"][name]) <= float(
            calibrate.temperature_reach(FB4, name)) + 1e-4, (name, used[name])
