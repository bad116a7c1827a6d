"""The key=value settings of the commands that read a run directory."""

import pytest

from aquajax import settings


def test_settings_are_read_and_each_bad_one_named():
    opts = settings.key_values(["farms=4", "disturbance.h_rel_sd=0.2", "shield=off"], ("farms", "shield"),
                               ("disturbance.",))
    assert opts == {"farms": "4", "disturbance.h_rel_sd": "0.2", "shield": "off"}
    assert settings.number(opts, "farms", int) == 4 and settings.number(opts, "seed", int, 7) == 7
    assert settings.flag(opts, "shield", True) is False and settings.flag({}, "shield", True) is True
    for call, message in (
            (lambda: settings.key_values(["farms"], ("farms",)), "setting 'farms' must be key=value"),
            (lambda: settings.key_values(["cages=3"], ("farms",), ("disturbance.",)),
             "unknown setting 'cages'; allowed: farms or disturbance.<field>"),
            (lambda: settings.number({"farms": "2.5"}, "farms", int), "farms='2.5' must be a whole number"),
            (lambda: settings.number({"cv": "high"}, "cv", float), "cv='high' must be a number"),
            (lambda: settings.flag({"shield": "maybe"}, "shield", True), "shield='maybe' must be true or false")):
        with pytest.raises(ValueError, match=message.replace("(", r"\(").replace(")", r"\)")):
            call()
