# Half the paper's noise on every source, rarer tracking freezes.
name: light
proprio_std: 0.005
action_std: 0.025
pixel_amplitude: 2
tracking_std: 0.005
freeze_frames: 20
freeze_prob: 0.005
# Training only: [start, end] frames over which every source rises from 0 to the values above (null: full
# noise from the first frame, as in the paper). Evaluation always applies the full noise.
ramp_frames: null
# Training only, instead of ramp_frames: [low, high] training success rates over which every source rises from
# 0 to its value (this process's episodes, an exponential mean over ramp_success_episodes; it never falls back;
# null: off). Until the noise starts the run is the noise-free run.
ramp_success: null
ramp_success_episodes: 200
