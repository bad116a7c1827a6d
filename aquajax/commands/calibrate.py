"""``aquajax-calibrate RECORDS.csv``: the growth model's coefficients fitted to a farm's records.

    aquajax-calibrate docs/examples/farm_records.csv fit=[h,kmin] growth=thailand out=calibration

Writes ``calibration.json`` (values, standard errors, intervals, correlations, residuals per
weighing, RMSE) and ``fit.png`` (records, fitted and preset trajectories) into ``out`` and prints
each coefficient. Every command then takes the calibrated model as
``growth.calibration=OUT/calibration.json``. The fit itself: :mod:`aquajax.farm.calibrate`.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
from pathlib import Path

from aquajax.config import settings
from aquajax.farm import calibrate
from aquajax.sim.growth import PRESETS

_D = calibrate.Options()


@dataclasses.dataclass(frozen=True)
class Settings:
    """aquajax-calibrate's settings; the defaults and ranges are the fit's (:class:`aquajax.farm.calibrate.Options`)."""

    fit: tuple[str, ...] | None = settings.option(_D.fit, help="the coefficients to fit (null: the model's "
                                                  "default, Yang's h,kmin, bioenergetics' ED_food,RA)",
                                                  choices=calibrate.FITTABLE)
    growth: str = settings.option(_D.preset, help="the growth preset the fit starts from", choices=sorted(PRESETS))
    out: str = settings.option("calibration", help="the directory calibration.json and fit.png go to")
    method: str = settings.option(_D.method, help="the optimiser", choices=calibrate.METHODS)
    steps: int = settings.option(_D.steps, calibrate.OPTION_RULES["steps"], "optimiser iterations at most")
    bounds: float = settings.option(_D.bounds, calibrate.OPTION_RULES["bounds"],
                                    "each coefficient within [preset / bounds, preset * bounds]")
    learning_rate: float = settings.option(_D.learning_rate, calibrate.OPTION_RULES["learning_rate"],
                                           "Adam's, on the log scale")
    temperature: float = settings.option(_D.temperature, help="degC, where the records give none")
    DO: float = settings.option(_D.DO, help="mg/l, where the records give none")
    UIA: float = settings.option(_D.UIA, help="mg/l, where the records give none")
    max_gap: int = settings.option(_D.max_gap, calibrate.OPTION_RULES["max_gap"], "days between two rows at most")
    holdout: tuple[str, ...] = settings.option(_D.holdout, help="cages of the records (their cage column) left out "
                                               "of the fit and predicted by it")


def parse(argv: list[str] | None) -> tuple[Path, calibrate.Options, Path]:
    parser = argparse.ArgumentParser(
        prog="aquajax-calibrate", formatter_class=argparse.RawDescriptionHelpFormatter,
        description="Fit the growth model's coefficients to a farm's records.",
        epilog=settings.help_text(Settings) + "\n\nexample: aquajax-calibrate docs/examples/farm_records.csv "
               "fit=[h,kmin] growth=thailand out=calibration; then any command: "
               "growth.calibration=calibration/calibration.json")
    parser.add_argument("records", type=Path, help="CSV: day,weight,feed_g[,n_weighed,weight_sd][,temperature,DO,UIA]")
    parser.add_argument("settings", nargs="*", metavar="key=value", help="the settings below")
    args = parser.parse_args(argv)
    chosen = dataclasses.asdict(settings.parse(Settings, args.settings))
    out = Path(chosen.pop("out"))
    return args.records, calibrate.Options(preset=chosen.pop("growth"), **chosen), out


def main(argv: list[str] | None = None) -> None:
    try:
        path, options, out = parse(argv)
        result = calibrate.calibrate(path, options)
    except ValueError as err:
        print(f"aquajax-calibrate: error: {err}", file=sys.stderr)
        sys.exit(2)
    out.mkdir(parents=True, exist_ok=True)
    (out / "calibration.json").write_text(json.dumps(result, indent=2) + "\n")
    calibrate.figure(result, out)
    for name, c in result["coefficients"].items():
        if c["identifiable"]:
            low, high = c["ci95"]
            print(f"[aquajax] {name} = {c['value']:.5g} (95 % interval {low:.5g}-{high:.5g}; preset {c['preset']:.5g})"
                  f"{'  at its bound' if c['at_bound'] else ''}")
        else:
            print(f"[aquajax] {name}: not identifiable: {c['reason']} (the model uses {c['used']:.5g})")
    for cage, h in result["holdout"].items():
        print(f"[aquajax] held-out cage {cage}: RMSE {h['rmse_g']:.3f} g ({h['rmse_pct_of_final']:.2f} % of its final "
              f"{h['final_g']:.1f} g; the preset's {h['preset_rmse_g']:.3f} g)")
    n_cages = len(result["cages"])
    of_cages = f" of {n_cages} cages" if n_cages > 1 else ""
    print(f"[aquajax] RMSE {result['rmse_g']:.3f} g over {len(result['weighings']) - n_cages} weighings{of_cages}; "
          f"{'converged' if result['converged'] else 'not converged'} in {result['iterations']} iterations")
    print(f"[aquajax] outputs in {out}; use the model with growth.calibration={out / 'calibration.json'}")


if __name__ == "__main__":
    main()
