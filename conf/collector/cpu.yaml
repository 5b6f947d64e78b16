# Frames are environment steps summed over workers.
total_frames: 1000000
frames_per_batch: 4000
workers: 2
normalize_observations: true
