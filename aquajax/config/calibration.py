"""Reading a ``calibration.json`` (written by ``aquajax-calibrate``): the preset it calibrated and
the coefficient values to use, for ``growth.calibration=PATH``."""

from __future__ import annotations

import json
from pathlib import Path


def coefficients_of(path: str | Path) -> tuple[str, dict[str, float]]:
    """(preset, coefficient -> value) of a ``calibration.json``: the model it calibrated."""
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"growth.calibration={str(path)!r} does not exist (write one with aquajax-calibrate)")
    try:
        content = json.loads(path.read_text())
        return content["preset"], {k: float(v["used"]) for k, v in content["coefficients"].items()}
    except (ValueError, KeyError, TypeError) as err:
        raise ValueError(f"growth.calibration={str(path)!r} is not a calibration.json of aquajax-calibrate "
                         f"({err})") from None
