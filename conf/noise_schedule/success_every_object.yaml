# @package _global_
# Ours, not the paper's: noise_schedule=success with the noise waiting for every object. Every source is off
# until the lowest of the objects' training success rates (each an exponential mean over ramp_success_episodes
# of that object's episodes in this collector process) reaches 0.1, rises linearly to its configured value at
# 0.3 and never falls back; until then the run is the noise-free run, bit for bit. Evaluation always applies
# the full noise. Why: a policy trained under heavy noise from before it grasps the quickstart's cup did not
# learn the cup in 400k more frames even with the noise removed, while the noise-free policy of the same frames
# learned it within 100k frames with or without noise (results/noise_heavy.md).
noise_schedule:
  name: success_every_object
noise:
  ramp_frames: null
  ramp_success: [0.1, 0.3]
  ramp_success_episodes: 200
  ramp_success_every_object: true
  # [start, end] frames over which the noise rises at the latest, whatever the success (null: the success alone).
  ramp_success_deadline: null
