# Half the paper's noise on every source, rarer tracking freezes.
name: light
proprio_std: 0.005
action_std: 0.025
pixel_amplitude: 2
tracking_std: 0.005
freeze_frames: 20
freeze_prob: 0.005
# How the noise starts in training (full from the first frame, or a curriculum): conf/noise_schedule/.
