# The scripted oracle grasp over an object set: python -m dexvip.evaluation.oracle_lift [objects=quick] [yaws=4] [oracle.lift_height=0.2]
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

# OracleParams (dexvip.sim.oracle): phase ends as fractions of the episode, lengths in metres, angles in radians
# (headings from world +y towards +x), joint targets in radians.
oracle:
  # Phases (fraction of the episode): above the grasp until approach_end, descend to it until descend_end,
  # fingers close over [fingers_start, fingers_end], the thumb over [thumb_start, thumb_end] (during the
  # descent, behind the object), lift over [lift_start, lift_end], then hold.
  approach_end: 0.25
  descend_end: 0.45
  fingers_start: 0.45
  fingers_end: 0.55
  thumb_start: 0.25
  thumb_end: 0.45
  lift_start: 0.57
  lift_end: 0.75
  hover_height: 0.1       # m above the grasp where the descent starts (palm-down grasps)
  grasp_height: 0.0       # m added to the region's mean height at the grasp point (wrap)
  back_offset: 0.03       # m the grasp site goes behind the grasp point along the fingers (wrap): the closed thumb clears a thin handle
  depth_offset: 1.0       # times the region's half-depth along the fingers, added to back_offset (wrap)
  lift_height: 0.15       # m the grasp rises during the lift
  palm_depth: 0.04        # m from the palm's surface to the grasp site: the site stays this far below the top
  axis_aspect: 1.8        # a region spread less than this ratio along/across its main axis is round
  half_hand_width: 0.04   # m: the grasp point stays this far inside the region's ends along its axis
  heading_step: 0.05      # rad between the headings the search tries
  reach_tolerance: 0.015  # m of inverse-kinematics error under which a placement is reachable
  heading_tolerance: 1.0  # rad: headings tried up to this far from the region's wanted one; none reachable: grasp the body
  pitches: [0.0, 0.5]     # rad the fingers tilt down (wrap): all headings at the first, then at the next ...
  turn_miss: 0.3          # ... when the first reaches no heading within this (rad) of the wanted one; the nearest wins
  finger_close: [1.6, 1.6, 1.6]            # closed finger joints (knuckle J2, middle J1, tip J0), wraps: at their limit
  thumb_open: [0.4, 0.2, 0.0, 0.0, 0.0]    # open thumb (THJ4..THJ0)
  thumb_close: [0.6, 1.2, 0.1, 0.4, -0.6]  # closed thumb, opposed (wrap, cup)
  # Grasp-type rules (dexvip.sim.oracle.choose_grasp_type), first match wins:
  flat_height: 0.07       # m: an object at most this tall ...
  pinch_min_width: 0.04   # ... whose region is at least this wide across its axis (m; narrower is a handle) ...
  flat_max_elongation: 4.5  # ... and shorter than this many widths gets the pinch
  round_max_width: 0.11   # m: a round region (no main axis) at most this wide, and no taller, gets the cup
  # Pinch: the closed thumb's tip goes just behind the region's near side; the fingers hook down with it during
  # the descent, tips beyond the far side, then squeeze the object against the thumb.
  pinch_height_fraction: 0.25  # height of the thumb tip as a fraction of the object's height
  pinch_min_height: 0.008      # m: lowest thumb-tip height (clear of the table)
  pinch_clearance: 0.006       # m between the thumb tip and the region's near side before closing
  pinch_pitch: 0.7             # rad the fingers tilt down: the hooked fingertips reach down beyond the far side
  pinch_preshape: [0.8, 0.0, 0.0]          # finger joints (J2, J1, J0) of the hook during the descent
  pinch_fingers: [1.4, 0.6, 0.4]           # finger joints (J2, J1, J0) of the squeeze (beyond contact)
  pinch_thumb: [0.6, 1.2, 0.1, 0.4, -0.6]  # closed thumb of the pinch (THJ4..THJ0)
  # Cup: the knuckles just behind the round region's centre, the palm just above its top; the thumb closes
  # behind its near side during the descent, the fingers curl over its far side.
  cup_gap: 0.01                  # m between the palm's knuckle line and the region's top
  cup_ahead: 0.01                # m the region's centre lies beyond the knuckles along the fingers
  cup_pitch: 0.5                 # rad the fingers tilt down: the palm's heel and the thumb meet the near side
  cup_fingers: [1.6, 1.6, 1.6]   # closed finger joints (J2, J1, J0) of the cup: all at their limit, to grip hard
  cup_thumb: [0.5, 1.3, 0.26, 0.5, -1.2]  # closed thumb of the cup (THJ4..THJ0): tip under the palm's heel
  # Plans tried before acting: at an episode's start the candidates (the rules' own plan; then with each
  # grasp type, the region and then the body around the centre of mass at each wrap pitch; the region with the
  # wanted heading turned by each of trial_turns; the region lifted only trial_lift_height) are simulated in
  # turn on a copy of the world's state, and the first that ends lifted is executed (none: the one lifted
  # longest). The oracle reads the simulator anyway; this makes it a planner with the world as its model.
  # 0: the rules' plan, untried.
  trials: 24
  trial_turns: [0.4, -0.4, 0.8, -0.8]  # rad
  trial_lift_height: 0.07  # m
