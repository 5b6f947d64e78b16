# The paper's noise (Supp. A): proprioception σ 0.01, actuation (σ not given in the paper: 0.05 in action
# units), pixels uniform integers in [-5, 5], tracking σ 1 cm and 20-frame freezes at random intervals.
name: heavy
proprio_std: 0.01
action_std: 0.05
pixel_amplitude: 5
tracking_std: 0.01
freeze_frames: 20
freeze_prob: 0.01
# How the noise starts in training (full from the first frame, or a curriculum): conf/noise_schedule/.
