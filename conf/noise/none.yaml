name: none
# Training only: [start, end] frames over which every source rises from 0 to the values above (null: full
# noise from the first frame, as in the paper). Evaluation always applies the full noise.
ramp_frames: null
