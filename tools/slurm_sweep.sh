#!/usr/bin/env bash
# UNTESTED HERE (no Slurm on this machine): an example of the per-case contract of `ndscd sweep`
# as a Slurm job array, the same contract tools/ray_sweep.py runs as Ray tasks (README.md,
# "Sweeps and tuning on Ray"). Every array task runs one case:
#   ndscd sweep --config X --only CASE --out OUT/cases/CASE --jobs 1
# and a dependent job merges the cases' summary.csv rows (header once, rows in case order) into
# OUT/summary.csv, the rows of the in-process `ndscd sweep` except each run's wall_s.
# The binary and the configs must be on a filesystem every node mounts at the same path.
#
# Usage (on the login node, from the repository root):
#   tools/slurm_sweep.sh configs/sweeps/heldout_early_tuned_a.toml target/sweeps/heldout_early_tuned_a
set -euo pipefail
config=${1:?usage: tools/slurm_sweep.sh CONFIG OUT}
out=${2:?usage: tools/slurm_sweep.sh CONFIG OUT}
bin=${NDSCD_BIN:-$PWD/target/release/ndscd}
mkdir -p "$out/cases" "$out/runs"
"$bin" sweep --config "$config" --list | cut -d' ' -f1 > "$out/cases.txt"
n=$(wc -l < "$out/cases.txt")
[ "$n" -gt 0 ] || { echo "slurm_sweep: no cases" >&2; exit 1; }
cp "$config" "$out/sweep.toml"

array=$(sbatch --parsable --array=1-"$n" --cpus-per-task=1 --job-name=ndscd-sweep \
  --output="$out/cases/%a.log" --wrap "
case=\$(sed -n \"\${SLURM_ARRAY_TASK_ID}p\" '$out/cases.txt')
'$bin' sweep --config '$config' --only \"\$case\" --out '$out/cases/'\"\$case\" --jobs 1")

sbatch --dependency=afterok:"$array" --job-name=ndscd-merge --output="$out/merge.log" --wrap "
first=\$(head -1 '$out/cases.txt')
head -1 '$out/cases/'\"\$first\"/summary.csv > '$out/summary.csv'
while read -r c; do
  tail -n +2 '$out/cases/'\"\$c\"/summary.csv >> '$out/summary.csv'
  [ -f '$out/cases/'\"\$c\"/runs/\"\$c\".csv ] && mv '$out/cases/'\"\$c\"/runs/\"\$c\".csv '$out/runs/'
done < '$out/cases.txt'"
echo "slurm_sweep: $n cases in array job $array; summary in $out/summary.csv when the merge job ends"
