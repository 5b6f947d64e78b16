# The paper's observations: the motor stream plus egocentric RGB, depth and affordance map.
name: visual
visual: true
image_size: 64
