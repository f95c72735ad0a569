#!/usr/bin/env bash
# Regenerates every number and figure of docs/REPRODUCTION.md from a clean checkout:
#   1. builds ndscd (cargo --release) and the Python venv (tools/venv.sh);
#   2. runs the sweeps of configs/sweeps/ (paper_nominal, paper_aircraft, rates_nominal,
#      rates_aircraft, mapping_aircraft, derivative_nominal, derivative_aircraft, montecarlo,
#      montecarlo_late) into target/sweeps/<name>/;
#   3. draws Figs. 1-7 into docs/figures/ and prints the Monte Carlo table;
#   4. with --heldout: the held-out Monte Carlo of the tuned gains (configs/gains/, which
#      tools/tune_all.sh regenerates): heldout_{default,tuned_a,tuned_b} (both steady windows), Fig. 9
#      and its tables (docs/REPRODUCTION.md, "Tuned gains"; 3 sweeps of 960 runs, 851-875 s each measured
#      on the shared 2-core machine under load).
# Usage: tools/reproduce.sh [--jobs N] [--no-montecarlo] [--heldout]
set -euo pipefail
cd "$(dirname "$0")/.."

jobs=()
mc=1
heldout=0
while [ $# -gt 0 ]; do
  case "$1" in
    --jobs) jobs=(--jobs "$2"); shift 2 ;;
    --no-montecarlo) mc=0; shift ;;
    --heldout) heldout=1; shift ;;
    *) echo "usage: tools/reproduce.sh [--jobs N] [--no-montecarlo] [--heldout]" >&2; exit 2 ;;
  esac
done

start=$(date +%s)
cargo build --release --bin ndscd
tools/venv.sh
bin=target/release/ndscd
sweeps=(paper_nominal paper_aircraft rates_nominal rates_aircraft mapping_aircraft derivative_nominal
  derivative_aircraft)
[ "$mc" = 1 ] && sweeps+=(montecarlo montecarlo_late)
for s in "${sweeps[@]}"; do
  "$bin" sweep --config "configs/sweeps/$s.toml" --out "target/sweeps/$s" "${jobs[@]}"
done
.venv/bin/python tools/plots/plot_figures.py --sweep target/sweeps/paper_nominal \
  --sweep target/sweeps/paper_aircraft --out docs/figures
if [ "$mc" = 1 ]; then
  .venv/bin/python tools/plots/plot_montecarlo.py --sweep target/sweeps/montecarlo --out docs/figures
  .venv/bin/python tools/plots/plot_montecarlo.py --sweep target/sweeps/montecarlo_late
fi
if [ "$heldout" = 1 ]; then
  for g in default tuned_a tuned_b; do
    "$bin" sweep --config "configs/sweeps/heldout_${g}.toml" --out "target/sweeps/heldout_${g}" "${jobs[@]}"
  done
  # summary.csv: steady window from 60 s; summary_from_150.csv: from 150 s (the same flights)
  for w in 60 150; do
    f=summary.csv
    [ "$w" = 150 ] && f=summary_from_150.csv
    .venv/bin/python tools/plots/plot_heldout.py --file "$f" --name "from$w" --out docs/figures \
      --sweep default=target/sweeps/heldout_default --sweep A=target/sweeps/heldout_tuned_a \
      --sweep B=target/sweeps/heldout_tuned_b
  done
fi
echo "reproduce: done in $(( $(date +%s) - start )) s; figures in docs/figures, sweeps in target/sweeps"
