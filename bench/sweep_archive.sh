# Sourced by the resumable sweeps (bench/compare.sh, bench/noise_seeds.sh): one Hydra multirun job at a
# time, each evaluated run archived at once (the run without its checkpoints and logger copies: what the
# reports and bench/learning_table.py read); a sweep starts by restoring the archive, and an archived run is
# skipped (its summary marks it done), so a sweep whose run folders were lost still completes where the archive
# was kept. Archives are not committed: results/ keeps a finding's compact tables (bench/learning_table.py).
# The sourcing script sets sweep_dir (where Hydra writes the runs) and archive (a folder under outputs/archive/).
failed=0

restore_archive() {
  mkdir -p "$sweep_dir" "$archive"
  cp -rn "$archive"/. "$sweep_dir"/
}

archive_evaluated() {
  for run in "$sweep_dir"/*/; do
    grep -qs '"evaluation"' "$run/summary.json" || continue
    kept="$archive/$(basename "$run")"
    # Archived already: a skipped job only appends its start lines to train.log.
    cmp -s "$run/summary.json" "$kept/summary.json" && continue
    mkdir -p "$kept"
    cp -r "$run"/summary.json "$run"/metrics.jsonl "$run"/train.log "$run"/.hydra "$run"/eval "$kept"/
  done
}

# A failed job is reported and the others still run; $failed says whether any failed.
sweep() {
  python -m dexvip.train -m "$@" || { echo "sweep: failed: $*" >&2; failed=1; }
  archive_evaluated
}
