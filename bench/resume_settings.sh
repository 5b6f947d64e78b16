#!/usr/bin/env bash
# What a run's late training does from one state under other settings: a finished run is continued from one of
# its kept checkpoints once under each setting given, each in its own copy of the run
# (outputs/resumes/<run>-from<frames>/<label>/), each evaluated after training. A resumed run is deterministic
# (two resumes of one setting log the same values to the last digit), but with two collector processes it does
# not repeat the original run's own continuation: the resumed default is one more draw from that state.
#
#   bash bench/resume_settings.sh RUN_DIR FRAMES "label=override ..." ["label=override ..." ...]
#   e.g. bash bench/resume_settings.sh outputs/collapse/none-seed0 1680000 "default=" \
#        "huber=agent.ppo.critic_loss=smooth_l1"
#
# RUN_DIR was trained with checkpoints_kept large enough to hold checkpoints/frames_<FRAMES>.pt; it is read,
# never written. A setting's overrides are added to the run's own (RUN_DIR/.hydra/overrides.yaml). EPISODES
# (evaluation episodes per object, default 20) can be set. Every continuation resumes in place: after an
# interruption rerun the same command; an evaluated one is skipped.
set -uo pipefail
cd "$(dirname "$0")/.."
run=${1:?run directory}
from=${2:?checkpoint frames}
shift 2
episodes=${EPISODES:-20}
snapshot="$run/checkpoints/frames_$(printf '%010d' "$from").pt"
[ -f "$snapshot" ] || { echo "resume_settings: no checkpoint $snapshot (kept: $(ls "$run/checkpoints" | tr '\n' ' '))" >&2; exit 2; }
# The run's own command line, without the keys each continuation sets itself.
mapfile -t base < <(python - "$run/.hydra/overrides.yaml" <<'EOF'
import sys, yaml
drop = ("resume=", "hydra.run.dir=", "eval.after_training_episodes_per_object=")
for item in yaml.safe_load(open(sys.argv[1])):
    if not item.startswith(drop):
        print(item)
EOF
)
failed=0
for setting in "$@"; do
  label=${setting%%=*}
  read -r -a extra <<< "${setting#*=}"
  dest="outputs/resumes/$(basename "$run")-from$from/$label"
  if grep -qs '"evaluation"' "$dest/summary.json"; then continue; fi
  if [ ! -f "$dest/checkpoints/last.pt" ]; then
    mkdir -p "$dest/checkpoints"
    cp "$run/metrics.jsonl" "$dest/"
    cp "$snapshot" "$dest/checkpoints/last.pt"
  fi
  python -m dexvip.train "${base[@]}" "${extra[@]}" resume=true \
    eval.after_training_episodes_per_object="$episodes" hydra.run.dir="$dest" \
    || { echo "resume_settings: failed: $label" >&2; failed=1; }
done
exit $failed
