# The scripted oracle grasp over an object set: python -m dexvip.sim.oracle [objects=quick] [yaws=4] [oracle.lift_height=0.2]
# Prints each object's lift rate over `yaws` evenly spaced yaws in [0, 180) degrees, then one summary line.
defaults:
  - oracle_schema
  - env: adroit_table
  - obs: state
  - objects: all
  - _self_

yaws: 10
seed: 0

hydra:
  run:
    dir: outputs/oracle/${now:%Y-%m-%d}/${now:%H-%M-%S}
  output_subdir: null
  job:
    chdir: false

# OracleParams (dexvip.sim.oracle): phase ends as fractions of the episode, lengths in metres, angles in radians.
oracle:
  approach_end: 0.25
  descend_end: 0.45
  fingers_end: 0.55
  thumb_start: 0.25
  thumb_end: 0.45
  lift_start: 0.57
  lift_end: 0.75
  hover_height: 0.1
  grasp_height: 0.0
  back_offset: 0.0
  depth_offset: 1.0
  lift_height: 0.15
  palm_depth: 0.04
  axis_aspect: 1.8
  half_hand_width: 0.04
  heading_step: 0.05
  reach_tolerance: 0.005
  finger_close: [1.4, 1.4, 1.4]
  thumb_open: [0.4, 0.2, 0.0, 0.0, 0.0]
  thumb_close: [0.6, 1.2, 0.1, 0.4, -0.6]
