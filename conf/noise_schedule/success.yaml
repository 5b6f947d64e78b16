# @package _global_
# Ours, not the paper's: in training the noise waits for the policy to grasp. Every source is off until the
# training success of this collector process's recent episodes (an exponential mean over
# ramp_success_episodes) reaches 0.1, rises linearly to its configured value at 0.3 and never falls back.
# A source at zero scale draws no random numbers, so until then the run is the noise-free run, bit for bit.
# Evaluation always applies the full noise. Why: under full noise from the first frame the quickstart's
# shaping often settles on the hand hovering off the table before any grasp is found
# (results/noise_heavy.md); a policy that grasps keeps learning once the noise comes.
noise_schedule:
  name: success
noise:
  ramp_frames: null
  ramp_success: [0.1, 0.3]
  ramp_success_episodes: 200
  ramp_success_every_object: false
  # [start, end] frames over which the noise rises at the latest, whatever the success (null: the success alone).
  ramp_success_deadline: null
