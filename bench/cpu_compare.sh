#!/usr/bin/env bash
# The method comparison of results/cpu_compare (conf/experiment/cpu_compare.yaml): every method, the
# affordance+touch ablation and DexVIP under heavy noise, seed by seed, then the report. Every job resumes in
# place and a finished, evaluated job is skipped, so after an interruption rerun this script as it is.
# (The affordance-only ablation is method=graff: reward=aff is GRAFF's reward exactly.)
# Every evaluated run is archived in outputs/archive/cpu_compare/ (bench/sweep_archive.sh); its table for
# results/cpu_compare/runs.csv: bench/learning_table.py. The exit status says whether any job failed.
set -uo pipefail
cd "$(dirname "$0")/.."
seeds=${SEEDS:-"0 1 2"}
sweep_dir=outputs/sweeps/cpu_compare
archive=outputs/archive/cpu_compare
source bench/sweep_archive.sh
restore_archive
# One job per multirun, so that each run is archived as soon as it is evaluated.
for seed in $seeds; do
  for method in dexvip graff noprior com touch; do
    sweep experiment=cpu_compare seed="$seed" method="$method"
  done
  sweep experiment=cpu_compare seed="$seed" method=dexvip reward=aff_touch
  sweep experiment=cpu_compare seed="$seed" method=dexvip noise=heavy
  sweep experiment=cpu_compare seed="$seed" method=dapg
done
python -m dexvip.report 'dirs=[outputs/sweeps/cpu_compare]' out_dir=results/cpu_compare || failed=1
exit $failed
