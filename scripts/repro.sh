#!/usr/bin/env bash
# Reproduce the paper's Tables 4-6 and Figures 5-6 under each MDP preset, then write
# the reports.   Usage: scripts/repro.sh [mdp ...]   (default: tracking literal authors_code)
# Jobs run two at a time (this machine has 2 cores); extra Hydra overrides via $REPRO_ARGS.
set -euo pipefail
cd "$(dirname "$0")/.."
BIN=.venv/bin
MDPS=${*:-tracking literal authors_code}
EXPERIMENTS="paper_table4 paper_table5 paper_table6 paper_fig5_cage paper_fig6_tank"
mkdir -p results
start=$(date +%s)
for mdp in $MDPS; do
  for experiment in $EXPERIMENTS; do
    echo "$experiment $mdp"
  done
done | xargs -P 2 -L 1 bash -c '
  log=results/$0.$1.log
  t0=$(date +%s)
  .venv/bin/aquajax-train +experiment=$0 mdp=$1 output.progress=false ${REPRO_ARGS:-} > "$log" 2>&1
  echo "[repro] $0 mdp=$1 done in $(( $(date +%s) - t0 )) s (log: $log)"
'
for mdp in $MDPS; do
  for table in paper_table4 paper_table5 paper_table6; do
    $BIN/aquajax-report "results/$table/$mdp/latest" > /dev/null
  done
done
$BIN/python scripts/repro_summary.py results $MDPS
echo "[repro] all done in $(( $(date +%s) - start )) s; summary in results/REPORT.md"
