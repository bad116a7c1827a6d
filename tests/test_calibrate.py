"""Calibration to a farm's records: known coefficients recovered, honest intervals, flat directions
reported, bad records refused with their row, and the calibrated model taken by every command."""

import json
import re

import numpy as np
import pytest

from aquajax import config
from aquajax.commands import calibrate as calibrate_command
from aquajax.farm import calibrate, farmsim, records
from aquajax.sim import forcing, growth

TRUE = dict(h=0.75, kmin=0.0016)


def _records(tmp_path, name="farm.csv", **kwargs):
    path = tmp_path / name
    records.write(path, farmsim.simulated(growth.preset("thailand", **TRUE), **dict(dict(days=200), **kwargs)))
    return path


def test_noise_free_records_give_back_the_coefficients(tmp_path):
    result = calibrate.calibrate(_records(tmp_path))
    for name, truth in TRUE.items():
        c = result["coefficients"][name]
        assert c["identifiable"] and abs(c["value"] / truth - 1) < 1e-3, (name, c)
        assert c["preset"] == growth.PRESETS["thailand"][name]
    assert result["converged"] and result["rmse_g"] < 0.01
    assert len(result["weighings"]) == 16 and result["dof"] == 13  # 15 residuals, 2 coefficients


@pytest.mark.slow  # 11 s: make test-all
def test_padding_the_records_changes_nothing_but_the_programs_shape(tmp_path):
    rec = records.load(_records(tmp_path, n_weighed=50, cv=0.1, seed=3))
    plain, padded = calibrate.calibrate(rec), calibrate.calibrate(rec, padded_to=(260, 30))
    for name in TRUE:
        a, b = plain["coefficients"][name], padded["coefficients"][name]
        assert b["used"] == pytest.approx(a["used"], rel=1e-4) and b["identifiable"] == a["identifiable"]
    assert padded["dof"] == plain["dof"] and padded["rmse_g"] == pytest.approx(plain["rmse_g"], rel=1e-3)
    assert len(padded["trajectory"]["fitted_g"]) == 200
    with pytest.raises(ValueError, match="shorter than the records"):
        calibrate.calibrate(rec, padded_to=(100, 30))


def test_adam_gets_there_too(tmp_path):
    result = calibrate.calibrate(_records(tmp_path), calibrate.Options(method="adam", steps=2000))
    for name, truth in TRUE.items():
        assert abs(result["coefficients"][name]["value"] / truth - 1) < 1e-2


@pytest.mark.slow  # a science check, 20 fits of 300 days: make test-all
def test_intervals_from_sampled_weighings_cover_the_truth_in_most_seeds(tmp_path):
    """300 days fed from level 0.9 down to 0.3, 200 fish weighed every week (weights scattered with
    a CV of 0.1): in each of 20 seeds both coefficients are identified, and each one's 95 % interval
    covers the truth in at least 16 of the 20 (the share a 95 % interval should give, less the
    binomial spread: P(X < 16) = 1.6 % for X ~ Bin(20, 0.95); measured on 2026-12-18: h 20, kmin 19)."""
    covered = {name: 0 for name in TRUE}
    for seed in range(20):
        path = _records(tmp_path, days=300, level=np.linspace(0.9, 0.3, 300), every=7, n_weighed=200, cv=0.1,
                        seed=seed)
        result = calibrate.calibrate(path)
        for name, truth in TRUE.items():
            c = result["coefficients"][name]
            assert c["identifiable"], (seed, name, c["reason"])
            covered[name] += c["ci95"][0] <= truth <= c["ci95"][1]
    assert min(covered.values()) >= 16, covered


@pytest.mark.slow  # 15 s: make test-all
def test_a_coefficient_the_weighings_barely_constrain_is_held_at_its_preset(tmp_path):
    """30 fish with a CV of 0.2 every 14 days at one feeding level: kmin is left open by the noise;
    it is reported, held at the preset, and h fitted alone."""
    path = _records(tmp_path, n_weighed=30, cv=0.2, every=14, seed=1)
    c = calibrate.calibrate(path)["coefficients"]
    assert not c["kmin"]["identifiable"] and "held at its preset value" in c["kmin"]["reason"]
    assert c["kmin"]["used"] == pytest.approx(growth.PRESETS["thailand"]["kmin"])
    assert c["h"]["identifiable"] and c["h"]["ci95"][0] < c["h"]["value"] < c["h"]["ci95"][1]


@pytest.mark.slow  # 13 s: make test-all
def test_a_flat_direction_is_reported_not_given_as_a_number(tmp_path):
    """h and rho enter the model only as their product: the records fix h * rho (and kmin), not h
    or rho alone."""
    result = calibrate.calibrate(_records(tmp_path), calibrate.Options(fit=("h", "rho", "kmin")))
    assert result["coefficients"]["kmin"]["identifiable"]
    for name in ("h", "rho"):
        c = result["coefficients"][name]
        assert not c["identifiable"] and c["value"] is None and c["ci95"] is None
        assert "flat direction" in c["reason"] or "correlation" in c["reason"]
    product = result["coefficients"]["h"]["used"] * result["coefficients"]["rho"]["used"]
    assert abs(product / TRUE["h"] - 1) < 1e-3  # the combination the records do fix


def _bad(tmp_path, text):
    path = tmp_path / "bad.csv"
    path.write_text(text)
    return path


GOOD_ROWS = "1,5,0.12\n8,,0.15\n15,8,0.2\n22,,0.25\n29,12,0.3\n"


@pytest.mark.parametrize("text, message", [
    ("day,weight\n1,5\n", "no column 'feed_g'"),
    ("day,weight,feed_g\n1,5,0.1\n1,6,0.1\n8,7,0.1\n15,8,0.1\n", "line 3: day 1 repeats"),
    ("day,weight,feed_g\n1,5,0.1\n8,6,0.1\n4,7,0.1\n15,8,0.1\n", "line 4: day 4 comes before"),
    ("day,weight,feed_g\n1,5,0.1\n8,0,0.1\n15,8,0.1\n22,9,0.1\n", r"line 3: weight='0' must be > 0"),
    ("day,weight,feed_g\n1,5,0.1\n8,-2,0.1\n15,8,0.1\n22,9,0.1\n", r"line 3: weight='-2' must be > 0"),
    ("day,weight,feed_g\n1,5,0.1\n8,6,\n15,8,0.1\n22,9,0.1\n", "line 3: feed_g is missing"),
    ("day,weight,feed_g\n1,5,0.1\n8,6,-1\n15,8,0.1\n22,9,0.1\n", r"line 3: feed_g='-1' must be >= 0"),
    ("day,weight,feed_g\n1,5,0.1\n8,6,0.1\n15,,0.1\n", "hold 2 weighing"),
    ("day,weight,feed_g\n1,5,0.1\n8,6,0.1\n60,8,0.1\n70,9,0.1\n", "line 4: 52 days since the row above"),
    ("day,weight,feed_g\n1,5,0.1\n8,six,0.1\n15,8,0.1\n", "line 3: weight='six' is not a number"),
    ("day,weight,feed_g\n1.5,5,0.1\n8,6,0.1\n15,8,0.1\n", "line 2: day='1.5' must be a whole number"),
    ("day,weight,feed_g,n_weighed\n1,5,0.1,3\n", "n_weighed and weight_sd go together"),
    ("day,weight,feed_g,n_weighed,weight_sd\n1,5,0.1,0,1\n8,6,0.1,3,1\n15,8,0.1,3,1\n", "n_weighed='0'"),
])
def test_bad_records_are_refused_naming_the_row(tmp_path, text, message):
    with pytest.raises(ValueError, match=message):
        records.load(_bad(tmp_path, text))


def test_records_hold_each_ration_until_the_next_row_and_interpolate_the_water(tmp_path):
    rec = records.load(_bad(tmp_path, "day,weight,feed_g,temperature\n1,5,0.1,28\n4,,0.2,\n6,7,0.3,30\n8,8,,\n"))
    np.testing.assert_array_equal(rec.day, np.arange(1, 9))
    np.testing.assert_allclose(rec.feed_g[:7], [0.1, 0.1, 0.1, 0.2, 0.2, 0.3, 0.3])
    np.testing.assert_allclose(rec.water["temperature"], [28, 28.4, 28.8, 29.2, 29.6, 30, 30, 30])
    assert rec.weighed.sum() == 3 and np.isnan(rec.weight_se).all()


def test_bad_settings_are_one_line_errors(tmp_path):
    path = _records(tmp_path)
    for options, message in [(calibrate.Options(fit=("h", "w_floor")), "fit at least one of"),
                             (calibrate.Options(fit=()), "fit at least one of"),
                             (calibrate.Options(method="newton"), "method='newton' is unknown"),
                             (calibrate.Options(bounds=1.0), "bounds=1.0 is out of range; allowed: > 1"),
                             (calibrate.Options(preset="mars"), "growth='mars' is unknown")]:
        with pytest.raises(ValueError, match=message):
            calibrate.calibrate(path, options)
    with pytest.raises(ValueError, match="unknown setting 'fits'"):
        calibrate_command.parse([str(path), "fits=h"])
    assert calibrate_command.parse([str(path), "fit=[h,kmin,rho]", "steps=5"])[1].fit == ("h", "kmin", "rho")


def test_the_calibrated_model_is_a_growth_config(tmp_path):
    out = tmp_path / "cal"
    calibrate_command.main([str(_records(tmp_path)), f"out={out}"])
    assert (out / "fit.png").stat().st_size > 0
    content = json.loads((out / "calibration.json").read_text())
    setup = config.resolve(config.compose([f"growth.calibration={out / 'calibration.json'}",
                                           "+growth.overrides.rho=0.9"]))
    g = setup.params.env.growth
    assert float(g.h) == pytest.approx(content["coefficients"]["h"]["used"], rel=1e-6)
    assert float(g.kmin) == pytest.approx(content["coefficients"]["kmin"]["used"], rel=1e-6)
    assert float(g.rho) == pytest.approx(0.9)  # overrides on top
    with pytest.raises(ValueError, match="fitted from growth preset 'thailand', not growth.preset='paper'"):
        config.resolve(config.compose([f"growth.calibration={out / 'calibration.json'}", "growth=paper"]))
    with pytest.raises(ValueError, match="does not exist"):
        config.resolve(config.compose([f"growth.calibration={tmp_path / 'none.json'}"]))


def _in_water(tmp_path, params, temperature, name="water.csv", **kwargs):
    """Simulated records of fish grown by ``params`` in water at ``temperature``, the column given."""
    rows = farmsim.simulated(params, **dict(dict(days=120, every=7, temperature=temperature), **kwargs))
    path = tmp_path / name
    records.write(path, [dict(row, temperature=temperature) for row in rows])
    return path


def test_water_outside_the_models_temperatures_is_an_error_naming_the_presets_that_cover_it(tmp_path):
    """At 25 C the thailand preset's temperature factor is about 7e-55: its fish cannot grow, and
    a fit would not move (it used to print 'converged' and write the preset back)."""
    path = _in_water(tmp_path, growth.preset("paper"), 25.0)
    with pytest.raises(ValueError, match=r"day 1: 25 C lies outside growth=thailand's valid temperatures "
                                         r"\[Tmin, Tmax\] = \[27.64, 31.76\] C on 119 of 119 days.*growth=paper"):
        calibrate.calibrate(path)
    fitted = calibrate.calibrate(path, calibrate.Options(preset="paper", fit=("h",)))
    assert fitted["coefficients"]["h"]["value"] == pytest.approx(growth.PRESETS["paper"]["h"], rel=1e-3)
    with pytest.raises(ValueError, match=r"temperature=25 \(the setting: the records give none\)"):
        calibrate.calibrate(_records(tmp_path), calibrate.Options(temperature=25.0))


def test_fitted_temperatures_stay_in_the_models_valid_region(tmp_path):
    """Tmin < Topt < Tmax holds for any fit: each moves at most half the narrowest gap."""
    truth = growth.preset("paper", Tmin=22.0, Topt=31.5)
    result = calibrate.calibrate(_in_water(tmp_path, truth, 25.0, days=200),
                                 calibrate.Options(preset="paper", fit=("h", "Tmin", "Topt", "Tmax")))
    used = {name: c["used"] for name, c in result["coefficients"].items()}
    growth.validate(growth.preset("paper", **used))  # what every other command checks
    for name in growth.fitted_temperatures(growth.preset("paper")):
        reach = float(calibrate.temperature_reach(growth.preset("paper"), name))
        assert abs(used[name] - growth.PRESETS["paper"][name]) <= reach + 1e-4, (name, used[name])


def test_a_coefficient_at_its_bound_is_held_at_its_preset_even_alone(tmp_path):
    """Fish that grow 20 times faster than the preset allows: h ends at its bound (x 10) and is held
    at its preset value, as the docs say, also when no other coefficient is fitted."""
    path = _records(tmp_path)
    rec = records.load(path)
    fast = rec._replace(weight=np.where(rec.weighed, rec.weight[0] * (rec.weight / rec.weight[0]) ** 3, np.nan))
    result = calibrate.calibrate(fast, calibrate.Options(fit=("h",)))
    h = result["coefficients"]["h"]
    assert h["at_bound"] and not h["identifiable"] and h["used"] == pytest.approx(growth.PRESETS["thailand"]["h"])
    assert "held at its preset value, nothing else to fit" in h["reason"]
    assert result["fitted_jointly"] == []


def test_a_fit_that_cannot_move_is_an_error(tmp_path):
    """No feed: the records do not change with h (anabolism is fed), so there is nothing to fit."""
    path = tmp_path / "unfed.csv"
    rows = farmsim.simulated(growth.preset("thailand"), days=60, level=0.0, every=7)
    records.write(path, rows)
    with pytest.raises(ValueError, match=r"fit=\['h'\]: the records do not change with any of them"):
        calibrate.calibrate(path, calibrate.Options(fit=("h",)))


@pytest.mark.parametrize("column, value, message", [
    ("temperature", "-5", "temperature=-5 degC is outside the physical range [0, 45] degC"),
    ("DO", "50", "DO=50 mg/l is outside the physical range [0, 30] mg/l"),
    ("UIA", "-0.1", "UIA=-0.1 mg/l is outside the physical range [0, 10] mg/l"),
])
def test_water_values_outside_physical_bounds_are_refused_with_their_row(tmp_path, column, value, message):
    good = {"temperature": "29", "DO": "5", "UIA": "0"}[column]
    path = tmp_path / "r.csv"
    path.write_text(f"day,weight,feed_g,{column}\n1,5,0.1,{good}\n8,6,0.1,{value}\n15,8,0.1,{good}\n")
    with pytest.raises(ValueError, match=re.escape(f"line 3: {message}")):
        records.load(path)
    forcing_file = tmp_path / "water.csv"
    good = {"temperature": "29", "DO": "5", "UIA": "0"}
    cells = dict(good, **{column: value})
    second = f"2,{cells['temperature']},{cells['DO']},{cells['UIA']}\n"
    forcing_file.write_text("day,temperature,DO,UIA\n1,29,5,0\n" + second)
    with pytest.raises(ValueError, match=re.escape(f"forcing file {str(forcing_file)!r} line 3: {message}")):
        forcing.load_csv(forcing_file, 1, 5)


def _three_rations(tmp_path, params, cv=0.0, n_weighed=0):
    """Records of three cages fed 1, 2 and 3 % of body weight a day (feeding levels 1/3, 2/3 and 1
    of the 3 % maximal ration), each from its own stocking weight, in one file with a cage column."""
    rows = []
    for cage, level, w0 in (("low", 1 / 3, 6.0), ("mid", 2 / 3, 5.0), ("high", 1.0, 4.0)):
        for row in farmsim.simulated(params, days=150, level=level, every=7, w0=w0, n_weighed=n_weighed, cv=cv,
                                     seed=len(rows)):
            rows.append(dict(row, cage=cage))
    path = tmp_path / "cages.csv"
    records.write(path, rows)
    return path


def test_several_cages_are_fitted_together_with_shared_coefficients(tmp_path):
    truth = growth.preset("thailand", **TRUE)
    path = _three_rations(tmp_path, truth)
    result = calibrate.calibrate(path)
    assert [c["cage"] for c in result["cages"]] == ["low", "mid", "high"]
    for name, value in TRUE.items():  # three rations tell anabolism from catabolism
        c = result["coefficients"][name]
        assert c["identifiable"] and abs(c["value"] / value - 1) < 1e-3, (name, c)
    assert result["rmse_g"] < 0.02 and result["dof"] == 3 * 22 - 2
    assert {row["cage"] for row in result["weighings"]} == {"low", "mid", "high"}
    with pytest.raises(ValueError, match=r"hold 3 cages \(low, mid, high\)"):
        records.load(path)


def test_held_out_cages_are_predicted_by_the_fit_on_the_others(tmp_path):
    truth = growth.preset("thailand", **TRUE)
    path = _three_rations(tmp_path, truth, cv=0.1, n_weighed=50)
    result = calibrate.calibrate(path, calibrate.Options(holdout=("high",)))
    assert [c["cage"] for c in result["cages"]] == ["low", "mid"] and list(result["holdout"]) == ["high"]
    high = result["holdout"]["high"]
    assert high["rmse_pct_of_final"] < 3.0 and high["rmse_g"] < high["preset_rmse_g"]
    for bad, message in ((("top",), "holdout=top: no such cage in the records; cages: low, mid, high"),
                         (("low", "mid", "high"), "holds out every cage")):
        with pytest.raises(ValueError, match=re.escape(message)):
            calibrate.calibrate(path, calibrate.Options(holdout=bad))
    out = tmp_path / "cal"
    calibrate_command.main([str(path), "holdout=high", f"out={out}"])
    assert json.loads((out / "calibration.json").read_text())["holdout"]["high"]["rmse_g"] == pytest.approx(
        high["rmse_g"])
    assert (out / "fit.png").stat().st_size > 0
