import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from scipy.integrate import solve_ivp

from aquajax.sim import growth

P = growth.preset("thailand")
PAPER = growth.preset("paper")


def test_presets_and_do_threshold_fix():
    assert PAPER.Topt == 33.0 and PAPER.Tmin == 24.0 and PAPER.Tmax == 40.0
    assert P.Topt == 29.7 and P.Tmin == 27.64 and P.Tmax == 31.76
    # Table 2 swaps the DO thresholds; the presets use DOcrit > DOmin.
    assert PAPER.DOcrit == 1.0 and PAPER.DOmin == 0.3
    assert growth.preset("thailand", rho=0.9).rho == 0.9


@pytest.mark.parametrize(
    "call, match",
    [
        (lambda: growth.preset("nope"), "unknown growth preset 'nope'"),
        (lambda: growth.preset("paper", zeta=1.0), "unknown growth parameter"),
        (lambda: growth.preset("paper", Topt=50.0), "Tmin < Topt < Tmax"),
        (lambda: growth.preset("paper", DOmin=2.0), "DOmin < DOcrit"),
        (lambda: growth.preset("paper", rho=3.0), "rho=3.0"),
    ],
)
def test_bad_preset_input(call, match):
    with pytest.raises(ValueError, match=match):
        call()


@pytest.mark.parametrize("params", [P, PAPER])
def test_tau_branches(params):
    p = params
    assert float(growth.tau(p.Topt, p)) == pytest.approx(1.0)
    assert float(growth.tau(p.Tmax, p)) == pytest.approx(math.exp(-4.6), rel=1e-5)
    assert float(growth.tau(p.Tmin, p)) == pytest.approx(math.exp(-4.6), rel=1e-5)
    half_up = p.Topt + 0.5 * (p.Tmax - p.Topt)
    half_down = p.Topt - 0.5 * (p.Topt - p.Tmin)
    assert float(growth.tau(half_up, p)) == pytest.approx(math.exp(-4.6 / 16), rel=1e-5)
    assert float(growth.tau(half_down, p)) == pytest.approx(math.exp(-4.6 / 16), rel=1e-5)
    # Continuous at Topt from both sides.
    assert float(growth.tau(p.Topt + 1e-3, p)) == pytest.approx(1.0, abs=1e-6)


def test_tau_swapped_denominators_matter_only_for_asymmetric_calibration():
    swapped = PAPER._replace(swap_tau_denominators=1.0)
    T = 36.0  # above Topt = 33: paper divides by Tmax - Topt = 7, swapped by Topt - Tmin = 9
    assert float(growth.tau(T, swapped)) == pytest.approx(math.exp(-4.6 * (3 / 9) ** 4), rel=1e-5)
    assert float(growth.tau(T, PAPER)) == pytest.approx(math.exp(-4.6 * (3 / 7) ** 4), rel=1e-5)
    sym = P._replace(swap_tau_denominators=1.0)
    assert float(growth.tau(30.5, sym)) == pytest.approx(float(growth.tau(30.5, P)), rel=1e-6)


def test_sigma_branches():
    # DOmin 0.3, DOcrit 1.0
    values = {0.0: 0.0, 0.3: 0.0, 0.65: 0.5, 1.0: 1.0, 1.0001: 1.0, 8.0: 1.0}
    for DO, expected in values.items():
        assert float(growth.sigma(DO, P)) == pytest.approx(expected, abs=1e-4), DO
    off = P._replace(apply_do_uia=0.0)
    assert float(growth.sigma(0.0, off)) == 1.0


def test_v_branches():
    # UIAcrit 0.06, UIAmax 1.4
    values = {0.0: 1.0, 0.059: 1.0, 0.06: 1.0, 0.73: 0.5, 1.4: 0.0, 3.0: 0.0}
    for UIA, expected in values.items():
        assert float(growth.v(UIA, P)) == pytest.approx(expected, abs=1e-5), UIA
    off = P._replace(apply_do_uia=0.0)
    assert float(growth.v(3.0, off)) == 1.0


def test_k_and_growth_rate_by_hand():
    assert float(growth.k(P.Tmin, P)) == pytest.approx(0.00133)
    assert float(growth.k(P.Tmin + 10, P)) == pytest.approx(0.00133 * math.exp(0.132), rel=1e-6)
    w, f, T = 100.0, 0.5, 29.7
    anabolism = 0.8 * 1.0 * f * 0.62 * (1 - 0.53) * 1.0 * 1.0 * w**0.67
    catabolism = 0.00133 * math.exp(0.0132 * (29.7 - 27.64)) * w**0.81
    got = float(growth.growth_rate(w, f, T, 5.0, 0.0, P))
    assert got == pytest.approx(anabolism - catabolism, rel=1e-5)
    # Limiting DO halves the anabolism; UIA above UIAmax removes it.
    half = float(growth.growth_rate(w, f, T, 0.65, 0.0, P))
    assert half == pytest.approx(0.5 * anabolism - catabolism, rel=1e-4)
    starving = float(growth.growth_rate(w, f, T, 5.0, 2.0, P))
    assert starving == pytest.approx(-catabolism, rel=1e-5)


def test_growth_rate_broadcasts():
    w = jnp.linspace(5.0, 400.0, 7)[:, None]
    f = jnp.linspace(0.01, 1.0, 3)[None, :]
    out = growth.growth_rate(w, f, 29.7, 5.0, 0.0, P)
    assert out.shape == (7, 3)
    assert bool(jnp.all(jnp.diff(out, axis=1) > 0))  # more feed, more growth


def _scipy_trajectory(feeds, w0, T=29.7):
    """Exact solution with the feeding level held for one day at a time."""
    p = {k: float(v) for k, v in P._asdict().items()}
    tau = math.exp(-p["kappa"] * ((p["Topt"] - T) / (p["Topt"] - p["Tmin"])) ** 4)
    kT = p["kmin"] * math.exp(p["j"] * (T - p["Tmin"]))
    out, w = [w0], w0
    for f in feeds:
        def rhs(t, y, f=f):
            return [p["h"] * f * p["b"] * (1 - p["a"]) * tau * y[0] ** p["m"] - kT * y[0] ** p["n"]]

        w = solve_ivp(rhs, (0.0, 1.0), [w], method="DOP853", rtol=1e-10, atol=1e-10).y[0, -1]
        out.append(w)
    return np.array(out)


def _jax_trajectory(feeds, w0, substeps, method):
    def body(w, f):
        w = growth.integrate(w, f, 29.7, 5.0, 0.0, P, 1.0, substeps, method)
        return w, w

    _, ws = jax.lax.scan(body, jnp.float32(w0), jnp.asarray(feeds, jnp.float32))
    return np.concatenate([[w0], np.asarray(ws)])


def test_integration_against_solve_ivp():
    rng = np.random.default_rng(0)
    feeds = rng.uniform(0.05, 0.35, size=90)
    exact = _scipy_trajectory(feeds, 6.24)
    rk4 = _jax_trajectory(feeds, 6.24, 2, "rk4")
    np.testing.assert_allclose(rk4, exact, rtol=2e-5)
    fine_euler = _jax_trajectory(feeds, 6.24, 64, "euler")
    np.testing.assert_allclose(fine_euler, exact, rtol=2e-3)
    daily_euler = _jax_trajectory(feeds, 6.24, 1, "euler")
    err_daily = np.max(np.abs(daily_euler / exact - 1))
    err_fine = np.max(np.abs(fine_euler / exact - 1))
    assert err_fine < err_daily < 0.05  # the paper's daily step: a few % off, converging


def test_weight_never_negative_or_nan():
    rng = np.random.default_rng(1)
    n = 20000
    w = np.concatenate([rng.uniform(1e-3, 1e4, n - 4), [1e-3, 1e-3, 1e4, 1e4]])
    f = np.concatenate([rng.uniform(1e-6, 1.0, n - 4), [1e-6, 1.0, 1e-6, 1.0]])
    T = rng.uniform(0.0, 50.0, n)
    DO = rng.uniform(0.0, 20.0, n)
    UIA = rng.uniform(0.0, 5.0, n)
    for preset in ("paper", "thailand", "authors_code"):
        p = growth.preset(preset)
        for days, method in ((1.0, "euler"), (7.0, "euler"), (7.0, "rk4")):
            out = np.asarray(growth.integrate(w, f, T, DO, UIA, p, days, 1, method))
            assert np.all(np.isfinite(out)), (preset, days, method)
            assert np.all(out >= p.w_floor), (preset, days, method)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(w=-1.0), r"w=-1.0 is outside the allowed range: > 0 g"),
        (dict(f=1.5), r"f=1.5 is outside the allowed range: in \(0, 1\]"),
        (dict(f=0.0), r"f=0.0 is outside"),
        (dict(DO=-0.1), r"DO=-0.1 is outside"),
        (dict(UIA=float("nan")), r"UIA=nan is outside"),
    ],
)
def test_bad_inputs_are_rejected_before_jit(kwargs, match):
    args = dict(w=10.0, f=0.5, T=29.7, DO=5.0, UIA=0.0) | kwargs
    with pytest.raises(ValueError, match=match):
        growth.growth_rate(params=P, **args)
    with pytest.raises(ValueError, match=match):
        growth.integrate(params=P, **args)
    # Inside jit the same call traces fine (no host checks on tracers).
    jitted = jax.jit(lambda w: growth.integrate(w, 0.5, 29.7, 5.0, 0.0, P))
    assert float(jitted(10.0)) > 10.0


def test_integrate_bad_static_args():
    with pytest.raises(ValueError, match="unknown integrator 'heun'"):
        growth.integrate(10.0, 0.5, 29.7, 5.0, 0.0, P, method="heun")
    with pytest.raises(ValueError, match="substeps=0"):
        growth.integrate(10.0, 0.5, 29.7, 5.0, 0.0, P, substeps=0)
