"""The key=value settings of the commands that read a run directory or records: one declaration
each, typed and checked by the schema's validator, their --help made from it."""

import dataclasses
import re

import pytest

from aquajax.commands import advise, calibrate, farms, robustness
from aquajax.config import schema, settings
from aquajax.farm import calibrate as fit
from aquajax.farm import seasons
from aquajax.ranges import at_least, within


@dataclasses.dataclass(frozen=True)
class Example:
    day: int = settings.option(settings.REQUIRED, at_least(0), "the day")
    farms: int = settings.option(4, at_least(1), "how many")
    band: float = settings.option(0.05, within(0, 1, "()"), "the band", key="shield.band")
    shield: bool = settings.option(True, help="on or off")
    names: tuple[str, ...] = settings.option(("a",), help="some names", choices=("a", "b", "c"))
    alpha: float | None = settings.option(None, within(0, 1, "(]"), "a step")
    scenario: dict[str, float] = settings.option({}, help="a scenario's value", key="disturbance",
                                                 entries=schema.DisturbanceConfig)


def test_settings_are_typed_as_on_the_training_command_line():
    chosen = settings.parse(Example, ["day=3", "shield.band=0.1", "shield=false", "names=b,c", "alpha=0.5",
                                      "disturbance.h_rel_sd=0.2", "disturbance.do_event_days=3"])
    assert chosen == Example(day=3, farms=4, band=0.1, shield=False, names=("b", "c"), alpha=0.5,
                             scenario={"h_rel_sd": 0.2, "do_event_days": 3})
    assert isinstance(chosen.band, float) and isinstance(chosen.scenario["do_event_days"], int)
    assert settings.parse(Example, ["day=0", "names=[a]", "alpha=null"]).names == ("a",)
    assert settings.parse(Example, ["day=0", "names=c"]).names == ("c",)  # one entry of a list
    assert settings.parse(Example, ["day=0"]) == Example(day=0)  # the rest at their defaults


@pytest.mark.parametrize("words, message", [
    (["farms=3"], "day= is required (e.g. day=1)"),
    (["day"], "setting 'day' must be key=value"),
    (["day=1", "farm=3"], "unknown setting 'farm'; did you mean farms?"),
    (["day=1", "band=0.1"], "unknown setting 'band'"),  # typed shield.band
    (["day=1", "disturbance.h_rel=0.1"], "unknown setting 'disturbance.h_rel'; did you mean disturbance.h_rel_sd?"),
    (["day=1", "disturbance.name=all"], "unknown setting 'disturbance.name'"),
    (["day=2.5"], "day=2.5 must be a whole number"),
    (["day=-1"], "day=-1 is out of range; allowed: a whole number >= 0"),
    (["day=1", "shield.band=1"], "shield.band=1.0 is out of range; allowed: (0, 1)"),
    (["day=1", "shield=yes"], "shield='yes' must be true or false"),
    (["day=1", "names=a,d"], "names=['a', 'd'] must list one or more of ['a', 'b', 'c']"),
    (["day=1", "names=[]"], "names=[] must list one or more of"),
    (["day=1", "alpha=high"], "alpha='high' must be a finite number"),
    (["day=1", "disturbance.h_rel_sd=x"], "disturbance.h_rel_sd='x' must be a finite number"),
])
def test_each_bad_setting_is_one_line_naming_it(words, message):
    with pytest.raises(ValueError, match=re.escape(message)):
        settings.parse(Example, words, "e.g. day=1")


def test_help_lists_every_setting_with_its_default_and_range():
    text = settings.help_text(Example)
    for line in ("day=(required)", "shield.band=0.05", "names=[a]", "alpha=null", "disturbance.<field>=(none)",
                 "allowed: (0, 1)", "allowed: a, b, c", "h_rel_sd"):
        assert line in text, line


@pytest.mark.parametrize("command", [advise, calibrate, farms, robustness])
def test_every_command_reads_its_declaration(command, capsys):
    with pytest.raises(SystemExit):
        command.parse(["x", "--help"])
    shown = capsys.readouterr().out
    assert all(key.replace(".*", ".<field>") in shown for key in settings._fields(command.Settings))


def test_the_defaults_and_ranges_are_the_librarys():
    """Written once: each command's defaults and ranges are those of the library's options."""
    _, options, out = calibrate.parse(["r.csv"])
    assert options == fit.Options() and str(out) == "calibration"
    _, name, fields, options = farms.parse(["run"])
    assert (name, fields, options) == ("all", {}, seasons.Options())
    declared = {f.name: f.metadata.get("rule") for f in dataclasses.fields(farms.Settings)}
    assert all(declared[name] is rule for name, rule in seasons.OPTION_RULES.items())
    declared = {f.name: f.metadata.get("rule") for f in dataclasses.fields(calibrate.Settings)}
    assert all(declared[name] is rule for name, rule in fit.OPTION_RULES.items())
