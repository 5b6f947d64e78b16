# @package _global_
# The README's main job: CPU, a few objects, state observations, about 30 minutes on 2 cores,
# then a short evaluation and a summary.
defaults:
  - override /objects: quick
  - override /obs: state

collector:
  total_frames: 1000000
  frames_per_batch: 4000
  workers: 2
  worlds_per_worker: 10
