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
