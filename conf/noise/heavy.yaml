# The paper's noise (Supp. A): proprioception σ 0.01, actuation (σ not given in the paper: 0.05 in action
# units), pixels uniform integers in [-5, 5], tracking σ 1 cm and 20-frame freezes at random intervals.
name: heavy
proprio_std: 0.01
action_std: 0.05
pixel_amplitude: 5
tracking_std: 0.01
freeze_frames: 20
freeze_prob: 0.01
# Training only: [start, end] frames over which every source rises from 0 to the values above (null: full
# noise from the first frame, as in the paper). Evaluation always applies the full noise.
ramp_frames: null
# Training only, instead of ramp_frames: [low, high] training success rates over which every source rises from
# 0 to its value (this process's episodes, an exponential mean over ramp_success_episodes; it never falls back;
# null: off). Until the noise starts the run is the noise-free run.
ramp_success: null
ramp_success_episodes: 200
