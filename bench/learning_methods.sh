#!/usr/bin/env bash
# Every method of results/learning under the main job's preset and shaping (experiment=quickstart, the README's
# `python -m dexvip.train`), seed by seed: dexvip, graff, the affordance+touch ablation, touch, com, noprior,
# dapg and bc, each evaluated after training on 20 episodes per object. Every job resumes in place and a
# finished, evaluated job is skipped: after an interruption rerun this script as it is. Evaluated runs are
# archived in outputs/archive/learning_methods/ (bench/sweep_archive.sh); their rows for
# results/learning/runs.csv: python bench/learning_table.py outputs/archive/learning_methods/*.
# Arguments are added to every job's overrides; SEEDS and METHODS replace the defaults below (METHODS names
# method options, and aff_touch the ablation). Run it from a git worktree at the commit the results cite.
# The exit status says whether any job failed.
set -uo pipefail
cd "$(dirname "$0")/.."
seeds=${SEEDS:-"0 1 2"}
methods=${METHODS:-"dexvip graff aff_touch touch com noprior dapg bc"}
sweep_dir=${SWEEP_DIR:-outputs/sweeps/learning_methods}
archive=${ARCHIVE:-outputs/archive/learning_methods}
source bench/sweep_archive.sh
restore_archive
for seed in $seeds; do
  for method in $methods; do
    if [ "$method" = aff_touch ]; then choice=(method=dexvip reward=aff_touch); else choice=(method="$method"); fi
    sweep "${choice[@]}" seed="$seed" resume=auto eval.after_training_episodes_per_object=20 \
      hydra.sweep.dir="$sweep_dir" "hydra.sweep.subdir=${method}-seed${seed}" "$@"
  done
done
exit $failed
