# @package _global_
# The paper's: in training every noise source is at its configured value from the first frame.
noise_schedule:
  name: full
noise:
  # [start, end] training frames over which every source rises from 0 to its value (null: off).
  ramp_frames: null
  # [low, high] training success rates over which every source rises from 0 to its value (null: off).
  ramp_success: null
  ramp_success_episodes: 200
  ramp_success_every_object: false
  # The success gate's deadline (noise_schedule=success_every_object_deadline): no gate here, so null.
  ramp_success_deadline: null
