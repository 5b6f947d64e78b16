# Touch baseline: +1 at 30% touch, no pose supervision.
name: touch
succ: 1.0
touch: 1.0
aff_threshold: 0.0
# Each hand/affordance nearest distance counts at most this (m) in R_aff: bounds the penalty of an object
# knocked off the table (null: the paper's unbounded Chamfer distance).
aff_distance_cap: 0.5
touch_fraction_threshold: 0.3
# Supp. B hierarchical weights of R_pose: wrist, knuckles, middle and distal joints of every finger.
pose_weights: {wrist: 1.0, knuckle: 0.75, middle: 0.5, distal: 0.25}
