"""Today's ration from today's weighing, for every policy of a run: ``aquajax-advise RUN_DIR day=D weight=W``.

    aquajax-advise outputs/2026-12-17/10-00-00 day=120 weight=150 [records=FILE]
                   [growth.calibration=cal/calibration.json] [policy=q_seed0,mpc] [next=7]
                   [shield.band=0.05] [shield=false]

For each policy of the run (every seed's table as it deploys, and the baselines that act on
the day's weight: the DP and searched tables, the fine DP, MPC re-planned from the weighing, the
weighing-driven feeding chart ``feedback`` and the one-step inverses) it gives today's feeding
level, the ration in g per fish and kg per cage of ``system.stocking`` fish, the temperature
(tanks), and the weight the model predicts at the next weighing (``next`` days on, the policy
acting every day on the predicted weight; for a shielded table, the advised level held, as the
shield checks it). The model is the run's, or the calibrated one
(``growth.calibration``): MPC, the fine DP, the DP tables, the inverses and every prediction
use it; the trained tables stay as trained.

The shield (on by default, ``shield=false`` turns it off) keeps each table's advice inside a
safety band: the actions allowed are those whose level (and temperature), held until the next
weighing, brings the model's fish within ``shield.band`` (default 5 %) of the reference there.
The table's own choice stands if allowed ("shield": null); else the allowed action it values
most ("restricted"); if none is allowed, the fallback policy's (``shield.fallback``, default the
fine DP: "fallback").

With ``records=FILE`` (the CSV of :mod:`aquajax.farm.records`), each table first keeps learning from
the farm's logged days (:mod:`aquajax.farm.online`) and the updated tables are written to
``RUN_DIR/online/``; the advice is then that of the updated tables. Writes ``RUN_DIR/advice.json``
and prints a table.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
from pathlib import Path

import jax.numpy as jnp

from aquajax.config import calibration, settings
from aquajax.farm import advice, online, records
from aquajax.ranges import above, at_least, within
from aquajax.reporting import rundir
from aquajax.sim import growth

NOTES = (  # the note column's words, and what they mean
    ("restricted", "shield: restricted: the table's own action would leave the band at the next weighing; "
                   "the allowed action it values most"),
    ("fallback", "shield: fallback: no action of the table stays in the band; the fallback policy's "
                 "(shield.fallback)"),
    ("never", "never visited / never tried: training never reached this state, or never took this action "
              "in it; the value is the table's initial one"),
    ("beyond the table's grid", "beyond the table's grid: the weight lies outside the table's weight classes; "
                                "the nearest class's action"),
)


def table(found: dict) -> str:
    """One screen: the recommended ration first (which policy and why), then every policy's level,
    ration, temperature and predicted weight, and what the notes mean."""
    best, target = found["recommended"], found["reference_at_next_weighing_g"]
    a = found["policies"][best]
    water = f", water at {a['temperature_C']:.1f} C" if found["system"] == "tank" else ""
    lines = [f"[aquajax] feed today (day {found['day']}, fish of {found['weight_g']:g} g): "
             f"{a['ration_kg_per_cage']:.3f} kg per cage of {found['stocking']} fish "
             f"({a['ration_g_per_fish']:.2f} g per fish, {a['percent_body_weight']:.2f} % of body weight){water}",
             f"  policy {best}: its predicted weight at the next weighing (day {found['next_weighing_day']}, "
             f"{a['predicted_weight_g']:.1f} g) is the nearest to the reference ({target:.1f} g)",
             "[aquajax] every policy:",
             f"  {'policy':<20}{'level':>7}{'% bw':>7}{'g/fish':>9}{'kg/cage':>9}{'T C':>7}{'predicted g':>13}  note"]
    notes = []
    for name, a in found["policies"].items():
        note = "; ".join(x for x in (f"shield: {a['shield']}" if a["shield"] else "", a["note"]) if x)
        notes.append(note)
        lines.append(f"  {name:<20}{a['feeding_level']:>7.3f}{a['percent_body_weight']:>7.2f}"
                     f"{a['ration_g_per_fish']:>9.3f}{a['ration_kg_per_cage']:>9.3f}{a['temperature_C']:>7.2f}"
                     f"{a['predicted_weight_g']:>13.2f}  {note}")
    legend = [f"  {meaning}" for word, meaning in NOTES if any(word in note for note in notes)]
    return "\n".join(lines + (["[aquajax] notes:", *legend] if legend else []))


_SHIELD = advice.Shield()


@dataclasses.dataclass(frozen=True)
class Settings:
    """aquajax-advise's settings; the shield's defaults are :class:`aquajax.farm.advice.Shield`'s."""

    day: int = settings.option(settings.REQUIRED, at_least(0), "the culture day of today's weighing")
    weight: float = settings.option(settings.REQUIRED, above(0, " g"), "today's mean weight, g")
    records: str | None = settings.option(None, help="the farm's records (CSV): each table first learns from them")
    calibration: str | None = settings.option(None, help="a calibration.json of aquajax-calibrate: the model "
                                              "MPC, the DPs, the inverses and the predictions use",
                                              key="growth.calibration")
    policy: tuple[str, ...] | None = settings.option(None, help="the policies to advise (null: every policy of "
                                                     "the run)")
    next: int | None = settings.option(None, at_least(1, " days"), "days to the next weighing (null: the records' "
                                       "weighing interval, else 7)")
    shield: bool = settings.option(_SHIELD.on, help="keep each table's advice inside the safety band")
    band: float = settings.option(_SHIELD.band, within(0, 1, "()"), "the shield's band: relative distance to the "
                                  "reference allowed at the next weighing", key="shield.band")
    fallback: str = settings.option(_SHIELD.fallback, help="the policy advised where no action stays in the band",
                                    key="shield.fallback")
    alpha: float | None = settings.option(None, within(0, 1, "(]"), "online learning's step (null: the run's "
                                          "agent.alpha)", key="online.alpha")


def parse(argv: list[str] | None) -> tuple[Path, Settings]:
    parser = argparse.ArgumentParser(
        prog="aquajax-advise", formatter_class=argparse.RawDescriptionHelpFormatter,
        description="Today's ration from today's weighing, for every policy of a run.",
        epilog=settings.help_text(Settings) + "\n\nexample: aquajax-advise outputs/latest day=120 weight=150 "
               "records=farm.csv growth.calibration=cal/calibration.json")
    parser.add_argument("run_dir", type=Path, help="a finished aquajax-train run directory (or a point_NNN/)")
    parser.add_argument("settings", nargs="*", metavar="key=value", help="the settings below")
    args = parser.parse_args(argv)
    return args.run_dir, settings.parse(Settings, args.settings, "e.g. day=120 weight=150")


def run(run_dir: Path, chosen: Settings) -> dict:
    """Load the run, learn from the records if given, advise; write ``advice.json``; the advice."""
    shield = advice.Shield(on=chosen.shield, band=chosen.band, fallback=chosen.fallback)
    setup, q = rundir.load_run(run_dir)  # tables, or a deep learner's networks
    if setup.deep is not None and chosen.records is not None:
        raise ValueError(f"records={chosen.records!r}: the tables learn from a farm's records; {run_dir} holds "
                         f"learner={setup.learner}'s networks, which advise without them")
    model = setup.params.env
    if chosen.calibration is not None:
        preset, fitted = calibration.coefficients_of(chosen.calibration)
        trained_on = rundir.run_config(Path(run_dir))["growth"]["preset"]
        if preset != trained_on:
            raise ValueError(f"growth.calibration={chosen.calibration!r} was fitted from growth preset "
                             f"{preset!r}, the run's is {trained_on!r}")
        model = model._replace(growth=model.growth._replace(**{k: jnp.float32(v) for k, v in fitted.items()}))
        growth.validate(type(model.growth)(*(float(x) for x in model.growth)))
    next_days = 7 if chosen.next is None else chosen.next
    learnt = None
    if chosen.records is not None:
        rec = records.load(chosen.records)
        next_days = online.weighing_interval(rec) if chosen.next is None else chosen.next
        q, learnt = online.learn(setup, q, rec, model, chosen.alpha)
        online.write(Path(run_dir) / "online", q, learnt)
    found = advice.advise(setup, q, model, chosen.day, chosen.weight, next_days, chosen.policy, shield)
    found.update(records=chosen.records, calibration=chosen.calibration, online=learnt)
    (Path(run_dir) / "advice.json").write_text(json.dumps(found, indent=2) + "\n")
    return found


def main(argv: list[str] | None = None) -> None:
    try:
        run_dir, chosen = parse(argv)
        found = run(run_dir, chosen)
    except ValueError as err:
        print(f"aquajax-advise: error: {err}", file=sys.stderr)
        sys.exit(2)
    print(table(found))
    if found["online"]:
        print(f"[aquajax] tables updated from {found['online']['transitions']} logged days; "
              f"written to {Path(run_dir) / 'online'}")
    print(f"[aquajax] written to {Path(run_dir) / 'advice.json'}")


if __name__ == "__main__":
    main()
