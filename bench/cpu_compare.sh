#!/usr/bin/env bash
# The method comparison of results/cpu_compare (conf/experiment/cpu_compare.yaml): every method, the
# affordance+touch ablation and DexVIP under heavy noise, seed by seed, then the report. Every job resumes in
# place and a finished, evaluated job is skipped, so after an interruption rerun this script as it is.
# (The affordance-only ablation is method=graff: reward=aff is GRAFF's reward exactly.)
# A failed job is reported and the others still run; the exit status says whether any failed.
#
# Every evaluated run is also archived in results/cpu_compare/runs/ (the run without its checkpoints and
# logger copies: what the report reads), to be committed, and a new machine's sweep starts by restoring the
# archive: an archived run is skipped, so a sweep spread over machines that keep nothing still completes.
set -uo pipefail
cd "$(dirname "$0")/.."
seeds=${SEEDS:-"0 1 2"}
sweep_dir=outputs/sweeps/cpu_compare
archive=results/cpu_compare/runs
failed=0
mkdir -p "$sweep_dir" "$archive"
cp -rn "$archive"/. "$sweep_dir"/
archive_evaluated() {
  for run in "$sweep_dir"/*/; do
    grep -qs '"evaluation"' "$run/summary.json" || continue
    kept="$archive/$(basename "$run")"
    mkdir -p "$kept"
    cp -r "$run"/summary.json "$run"/metrics.jsonl "$run"/train.log "$run"/.hydra "$run"/eval "$kept"/
  done
}
sweep() {
  python -m dexvip.train -m experiment=cpu_compare "$@" || { echo "cpu_compare: failed: $*" >&2; failed=1; }
  archive_evaluated
}
# One job per multirun, so that each run is archived as soon as it is evaluated.
for seed in $seeds; do
  for method in dexvip graff noprior com touch; do
    sweep seed="$seed" method="$method"
  done
  sweep seed="$seed" method=dexvip reward=aff_touch
  sweep seed="$seed" method=dexvip noise=heavy
  sweep seed="$seed" method=dapg
done
python -m dexvip.report 'dirs=[outputs/sweeps/cpu_compare]' out_dir=results/cpu_compare || failed=1
exit $failed
