#!/usr/bin/env bash
# The heavy noise one source at a time, from one shared policy: every run starts from the checkpoint FROM
# (init_from: its weights, optimiser and observation statistics) and trains FRAMES more frames under one
# source of noise=heavy at full scale (noise_schedule=full), beside the same without noise and with all
# sources. Two runs at a time, one collector process of 20 worlds each (one core a run). Each run resumes in
# place (resume=auto: an interrupted run continues its own checkpoint); a run whose summary.json records
# FRAMES frames is skipped: after an interruption rerun this script as it is. Arguments are added to every
# run's overrides (e.g. the source run's agent.ppo.lr_schedule=adaptive). Then e.g.
#   python bench/learning_windows.py "none=$OUT/none" "heavy=$OUT/heavy" ... --metrics success_rate/cup_standin
# FROM, OUT (a folder under outputs/), FRAMES (400000), SEED (0) and SOURCES (all below) set the branches.
set -uo pipefail
cd "$(dirname "$0")/.."
from=${FROM:?FROM=<checkpoint to start from>}
out=${OUT:?OUT=<folder for the runs>}
frames=${FRAMES:-400000}
seed=${SEED:-0}
sources=${SOURCES:-"none heavy proprioception actuation tracking freezes"}
declare -A only=(
  [none]="noise=none"
  [heavy]="noise=heavy"
  [proprioception]="noise=heavy noise.action_std=0 noise.tracking_std=0 noise.freeze_prob=0"
  [actuation]="noise=heavy noise.proprio_std=0 noise.tracking_std=0 noise.freeze_prob=0"
  [tracking]="noise=heavy noise.proprio_std=0 noise.action_std=0 noise.freeze_prob=0"
  [freezes]="noise=heavy noise.proprio_std=0 noise.action_std=0 noise.tracking_std=0"
)
branch() {
  local name=$1; shift
  local dir="$out/$name"
  if grep -qs "\"frames\": $frames," "$dir/summary.json"; then return; fi
  # shellcheck disable=SC2086  # the source's overrides are words
  python -m dexvip.train reward=full ${only[$name]} noise_schedule=full seed="$seed" init_from="$from" \
    resume=auto collector.total_frames="$frames" collector.workers=1 collector.worlds_per_worker=20 \
    collector.update_threads=1 checkpoint_interval=100000 checkpoints_kept=4 \
    eval.after_training=false hydra.run.dir="$dir" "$@" > "$out/$name.log" 2>&1 \
    || { echo "noise_branches: $name failed (see $out/$name.log)" >&2; return 1; }
}
for name in $sources; do
  [[ -n ${only[$name]:-} ]] || { echo "noise_branches: unknown source $name (${!only[*]})" >&2; exit 2; }
done
mkdir -p "$out"
failed=0
pending=()
for name in $sources; do
  branch "$name" "$@" &
  pending+=($!)
  if (( ${#pending[@]} == 2 )); then
    for pid in "${pending[@]}"; do wait "$pid" || failed=1; done
    pending=()
  fi
done
for pid in "${pending[@]}"; do wait "$pid" || failed=1; done
exit $failed
