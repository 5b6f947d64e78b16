#!/usr/bin/env bash
# How often a late-training event (e.g. a collapse of training success) recurs from one state: a finished run
# is continued from one of its kept checkpoints REPLICATES times under each setting given, each replicate in
# its own copy of the run (outputs/resumes/<run>-from<frames>/<setting>-r<k>/), each evaluated after training.
# With two collector processes a resumed run does not repeat the original bit for bit (the order in which the
# workers' batches arrive varies), so the replicates of one setting are draws from that state.
#
#   bash bench/resume_replicates.sh RUN_DIR FRAMES "label=override ..." ["label=override ..." ...]
#   e.g. bash bench/resume_replicates.sh outputs/collapse/none-seed0 1680000 "default=" \
#        "huber=agent.ppo.critic_loss=smooth_l1"
#
# RUN_DIR was trained with checkpoints_kept large enough to hold checkpoints/frames_<FRAMES>.pt; it is read,
# never written. A setting's overrides are added to the run's own (RUN_DIR/.hydra/overrides.yaml). REPLICATES
# (default 3) and EPISODES (evaluation episodes per object, default 20) can be set. Every replicate resumes in
# place: after an interruption rerun the same command; an evaluated replicate is skipped. Then
#   python bench/learning_windows.py 'default/r0=outputs/resumes/...' ...
# puts them side by side.
set -uo pipefail
cd "$(dirname "$0")/.."
run=${1:?run directory}
from=${2:?checkpoint frames}
shift 2
replicates=${REPLICATES:-3}
episodes=${EPISODES:-20}
snapshot="$run/checkpoints/frames_$(printf '%010d' "$from").pt"
[ -f "$snapshot" ] || { echo "resume_replicates: no checkpoint $snapshot (kept: $(ls "$run/checkpoints" | tr '\n' ' '))" >&2; exit 2; }
# The run's own command line, without the keys each replicate sets itself.
mapfile -t base < <(python - "$run/.hydra/overrides.yaml" <<'EOF'
import sys, yaml
drop = ("resume=", "hydra.run.dir=", "eval.after_training_episodes_per_object=")
for item in yaml.safe_load(open(sys.argv[1])):
    if not item.startswith(drop):
        print(item)
EOF
)
failed=0
# Replicate by replicate, every setting within each, so that an interrupted sweep leaves the settings even.
for k in $(seq 0 $((replicates - 1))); do
  for setting in "$@"; do
    label=${setting%%=*}
    read -r -a extra <<< "${setting#*=}"
    dest="outputs/resumes/$(basename "$run")-from$from/$label-r$k"
    if grep -qs '"evaluation"' "$dest/summary.json"; then continue; fi
    if [ ! -f "$dest/checkpoints/last.pt" ]; then
      mkdir -p "$dest/checkpoints"
      cp "$run/metrics.jsonl" "$dest/"
      cp "$snapshot" "$dest/checkpoints/last.pt"
    fi
    python -m dexvip.train "${base[@]}" "${extra[@]}" resume=true \
      eval.after_training_episodes_per_object="$episodes" hydra.run.dir="$dest" \
      || { echo "resume_replicates: failed: $label r$k" >&2; failed=1; }
  done
done
exit $failed
