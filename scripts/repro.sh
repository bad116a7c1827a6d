#!/usr/bin/env bash
# Reproduce the paper's Tables 4-6 and Figures 5-6 under each MDP preset, then write
# the reports.   Usage: scripts/repro.sh [mdp ...]   (default: tracking literal authors_code)
# Each preset is one aquajax-study call: all its tank runs train in one compiled call, the
# cage runs in another, on every core. Extra overrides for every job via $REPRO_ARGS.
set -euo pipefail
cd "$(dirname "$0")/.."
BIN=.venv/bin
MDPS=${*:-tracking literal authors_code}
mkdir -p results
start=$(date +%s)
for mdp in $MDPS; do
  t0=$(date +%s)
  # shellcheck disable=SC2086  # REPRO_ARGS is a list of overrides
  $BIN/aquajax-study "$mdp" --results results --no-progress -- output.progress=false ${REPRO_ARGS:-} \
    > "results/study.$mdp.log" 2>&1
  echo "[repro] mdp=$mdp done in $(( $(date +%s) - t0 )) s (log: results/study.$mdp.log)"
done
for mdp in $MDPS; do
  for table in paper_table4 paper_table5 paper_table6; do
    $BIN/aquajax-report "results/$table/$mdp/latest" > /dev/null
  done
done
$BIN/python scripts/repro_summary.py results $MDPS
echo "[repro] all done in $(( $(date +%s) - start )) s; summary in results/REPORT.md"
