"""``aquajax-report``: a table of runs, with the paper's values and conclusions beside a paper table.

    aquajax-report results/paper_table5/tracking/latest   # a paper table: writes report.md and report.csv there
    aquajax-report multirun/2026-12-17/10-00-00           # any sweep or grid: one row per run

What the table holds and how each conclusion is decided: :mod:`aquajax.reporting.report`.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from aquajax.reporting import report


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(prog="aquajax-report", description=__doc__.splitlines()[0])
    parser.add_argument("root", type=Path, help="directory holding the runs (a run, a grid, a sweep, an experiment)")
    parser.add_argument("--table", choices=sorted(report.PAPER),
                        help="set the runs beside this paper table (default: the runs' experiment, if a paper table)")
    args = parser.parse_args(argv)
    try:
        path = report.write_report(args.root, args.table)
    except ValueError as err:
        raise SystemExit(f"aquajax-report: error: {err}") from None
    print(path.read_text())
    print(f"[aquajax] wrote {path} and {path.with_suffix('.csv')}")
if __name__ == "__main__":
    main()
