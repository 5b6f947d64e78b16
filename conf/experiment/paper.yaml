# @package _global_
# The paper's setting: all 27 objects, visual observations, 150M frames, 16 workers (a cluster job).
defaults:
  - override /objects: all
  - override /obs: visual

# The affordance map and points come from the affordance model's mask of each episode's first frame, as in the
# paper (assets/affordance/model.pt; python -m dexvip.affordance rebuilds it).
obs:
  affordance: predicted

collector:
  total_frames: 150000000
  frames_per_batch: 64000
  workers: 16
  worlds_per_worker: 4
checkpoint_interval: 1000000
