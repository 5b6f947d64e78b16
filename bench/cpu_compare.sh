#!/usr/bin/env bash
# The method comparison of results/cpu_compare (conf/experiment/cpu_compare.yaml): every method, the
# affordance+touch ablation and DexVIP under heavy noise, seed by seed, then the report. Every job resumes in
# place and a finished, evaluated job is skipped, so after an interruption rerun this script as it is.
# (The affordance-only ablation is method=graff: reward=aff is GRAFF's reward exactly.)
# A failed multirun is reported and the others still run; the exit status says whether any failed.
set -uo pipefail
cd "$(dirname "$0")/.."
seeds=${SEEDS:-"0 1 2"}
failed=0
sweep() {
  python -m dexvip.train -m experiment=cpu_compare "$@" || { echo "cpu_compare: failed: $*" >&2; failed=1; }
}
for seed in $seeds; do
  sweep seed="$seed" method=dexvip,graff,noprior,com,touch
  sweep seed="$seed" method=dexvip reward=aff_touch
  sweep seed="$seed" method=dexvip noise=heavy
  sweep seed="$seed" method=dapg
done
python -m dexvip.report 'dirs=[outputs/sweeps/cpu_compare]' out_dir=results/cpu_compare || failed=1
exit $failed
