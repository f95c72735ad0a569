#!/usr/bin/env bash
# Regenerates configs/gains/*.toml (docs/REPRODUCTION.md, "Tuned gains"): tools/tune.py for
# ndsc, dsc and bsc in experiment A (`position`: one common attitude loop, position loop tuned)
# and B (`both`: both loops tuned), the same budget for all six, into target/tune/<law>_<a|b>/
# (trials.csv, best.toml), then copies each best.toml to configs/gains/<law>_<a|b>.toml and
# draws the objective-versus-trial figure.
# Usage: tools/tune_all.sh [--budget N] [--address ADDR]   (default budget 80, a local Ray)
set -euo pipefail
cd "$(dirname "$0")/.."

budget=80
ray=()
while [ $# -gt 0 ]; do
  case "$1" in
    --budget) budget="$2"; shift 2 ;;
    --address) ray=(--address "$2"); shift 2 ;;
    *) echo "usage: tools/tune_all.sh [--budget N] [--address ADDR]" >&2; exit 2 ;;
  esac
done

start=$(date +%s)
cargo build --release --bin ndscd
tools/venv.sh
mkdir -p configs/gains
for exp in position both; do
  tag=a
  [ "$exp" = both ] && tag=b
  for law in ndsc dsc bsc; do
    .venv/bin/python tools/tune.py --law "$law" --experiment "$exp" --budget "$budget" \
      --out "target/tune/${law}_${tag}" "${ray[@]}" | tail -1
    cp "target/tune/${law}_${tag}/best.toml" "configs/gains/${law}_${tag}.toml"
  done
done
.venv/bin/python tools/plots/plot_tuning.py --tune target/tune --out docs/figures
echo "tune_all: done in $(( $(date +%s) - start )) s; gains in configs/gains, trials in target/tune"
