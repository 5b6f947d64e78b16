# Frames are environment steps summed over all worlds: workers processes x worlds_per_worker worlds.
# frames_per_batch / (workers * worlds_per_worker) steps per world per batch: a multiple of the episode
# length keeps episodes whole within a batch.
total_frames: 1000000
frames_per_batch: 4000
workers: 2
worlds_per_worker: 10
normalize_observations: true
# The normaliser's statistics (an exponential mean over about the last 10^4 observations of each process) are
# updated over this many training frames, then hold; null: updated to the end.
normalize_observations_until: null
# Torch threads of the PPO update (the collector processes wait for it: with 2 workers, 2 threads use both cores).
update_threads: 1
# Threads stepping the physics of one process's worlds (MuJoCo releases the GIL). With workers=1, 2 uses both
# cores for physics while the policy runs on the main thread; with one process per core, leave it at 1.
physics_threads: 1
