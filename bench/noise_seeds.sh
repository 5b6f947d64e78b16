#!/usr/bin/env bash
# The headline command at each noise level over four seeds: `python -m dexvip.train reward=full noise=<n>
# seed=<s>` (the quickstart as users run it: conf/experiment/quickstart.yaml, 1.8M frames), each run evaluated
# after training on 20 episodes per object under the noise it trained with.
# Seed by seed, noise-free first, so that every finished seed compares its noisy runs with its own noise-free
# one. Every job resumes in place and a finished, evaluated job is skipped: after an interruption rerun this
# script as it is. Evaluated runs are archived in outputs/archive/noise_seeds_headline/ (bench/sweep_archive.sh),
# then
#   python bench/learning_windows.py 'none/seed 0=outputs/archive/noise_seeds_headline/noise_none-seed0' ...
# puts them side by side per 100k-frame window, and bench/learning_table.py writes their rows for results/.
# Arguments are added to every job's overrides; SEEDS, NOISES, SWEEP_DIR and ARCHIVE replace the defaults below
# (NOISES="none heavy" runs the target's pair first; another design, e.g. critic=paper, wants SWEEP_DIR and
# ARCHIVE of its own). The exit status says whether any job failed.
set -uo pipefail
cd "$(dirname "$0")/.."
seeds=${SEEDS:-"0 1 2 3"}
noises=${NOISES:-"none heavy light"}
sweep_dir=${SWEEP_DIR:-outputs/sweeps/noise_seeds_headline}
archive=${ARCHIVE:-outputs/archive/noise_seeds_headline}
source bench/sweep_archive.sh
restore_archive
for seed in $seeds; do
  for noise in $noises; do
    sweep reward=full noise="$noise" seed="$seed" resume=auto eval.after_training_episodes_per_object=20 \
      hydra.sweep.dir="$sweep_dir" 'hydra.sweep.subdir=noise_${noise.name}-seed${seed}' "$@"
  done
done
exit $failed
