# @package _global_
# Ours, not the paper's: a success gate with a deadline. The noise waits until the policy
# grasps every object (the lowest of the objects' training success rates, each an exponential mean over
# ramp_success_episodes of that object's episodes in this collector process, from 0.1 to 0.3), and rises over
# frames 1.0M-1.2M at the latest, whatever the success; until then the run is the noise-free run, bit for bit.
# Evaluation always applies the full noise. Why the deadline: on some seeds the policy does not grasp the
# quickstart's cup within its 1.8M frames, and without it such a run would train without noise to the end
# (results/noise_heavy.md, "The gate with a deadline"). The frames suit the quickstart's budget: longer runs
# set their own (noise.ramp_success_deadline=[start,end]).
noise_schedule:
  name: success_every_object_deadline
noise:
  ramp_frames: null
  ramp_success: [0.1, 0.3]
  ramp_success_episodes: 200
  ramp_success_every_object: true
  ramp_success_deadline: [1000000, 1200000]
