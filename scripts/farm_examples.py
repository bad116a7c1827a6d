"""Write the example farm data of docs/examples/ (the README's "Bring your own farm data").

    .venv/bin/python scripts/farm_examples.py

- ``farm_records.csv``: 150 days of a simulated cage whose fish grow by other coefficients than
  the ``thailand`` preset's (h 0.72, kmin 0.0015), fed as farms do, a feeding level falling from
  0.55 to 0.35 as they grow, 50 fish weighed every 7 days (weights scattered with a coefficient of
  variation of 0.15, seed 0).
- ``farm_water.csv``: a year of weekly water readings (a seasonal temperature around 29 C, DO
  dipping in the warm weeks), the format of ``system.forcing_path``.
"""

from pathlib import Path

import numpy as np

from aquajax.farm import farmsim, records
from aquajax.sim import growth

OUT = Path(__file__).resolve().parent.parent / "docs" / "examples"


def main() -> None:
    OUT.mkdir(parents=True, exist_ok=True)
    truth = growth.preset("thailand", h=0.72, kmin=0.0015)
    records.write(OUT / "farm_records.csv",
                  farmsim.simulated(truth, days=150, level=np.linspace(0.55, 0.35, 150), every=7, n_weighed=50,
                                    cv=0.15, seed=0))
    days = np.arange(1, 337, 7)
    season = np.sin(2 * np.pi * (days - 60) / 365)
    with (OUT / "farm_water.csv").open("w") as handle:
        handle.write("day,temperature,DO\n")
        for day, s in zip(days, season, strict=True):
            handle.write(f"{day},{29.0 + 1.2 * s:.2f},{5.0 - 2.0 * max(s, 0.0):.2f}\n")


if __name__ == "__main__":
    main()
