#!/usr/bin/env bash
# The method comparison of results/compare (its protocol: results/compare/PROTOCOL.md; its preset:
# conf/experiment/compare.yaml): every row over its seeds as a few Hydra multiruns, then dexvip and graff on the
# ContactDB objects they never trained on, then the report. Every job resumes in place and a finished, evaluated
# job is skipped, so after an interruption rerun this script as it is. Run it from a git worktree at the commit
# the protocol names. Evaluated runs are archived in outputs/archive/compare/ (bench/sweep_archive.sh).
# The exit status says whether any job failed.
set -uo pipefail
cd "$(dirname "$0")/.."
sweep_dir=outputs/sweeps/compare
archive=outputs/archive/compare
source bench/sweep_archive.sh
restore_archive
sweep experiment=compare method=dexvip,graff seed=0..3
sweep experiment=compare method=dexvip noise=heavy noise_schedule=full,success_every_object_deadline seed=0..3
sweep experiment=compare method=dexvip reward=aff_touch seed=0..2
sweep experiment=compare method=touch,com,noprior,dapg,bc seed=0..2
for run in "$sweep_dir"/dexvip-full-noise_none-*-seed* "$sweep_dir"/graff-aff-noise_none-*-seed*; do
  held_out="$run/eval-heldout_contactdb"
  [ -f "$held_out/results.json" ] && continue
  python -m dexvip.evaluate sweep="$run" objects=heldout_contactdb episodes_per_object=20 \
    || { echo "compare: held-out evaluation failed: $run" >&2; failed=1; continue; }
  cp -r "$held_out" "$archive/$(basename "$run")/"
done
python -m dexvip.report "dirs=[$sweep_dir]" out_dir=results/compare || failed=1
exit $failed
