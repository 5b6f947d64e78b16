name: none
# How the noise starts in training (full from the first frame, or a curriculum): conf/noise_schedule/.
