# The grasping world (paper Sec. 3.1, Supp. E, F): 200 control steps at 100 Hz, 2 ms physics (5 substeps).
episode_steps: 200
control_timestep: 0.01
physics_timestep: 0.002
# The object is rotated about z by a yaw drawn uniformly in this range (degrees) at every reset.
yaw_range_deg: [0.0, 180.0]
# Table centre (m, world x/y); the object rests on the table top (z = 0) with this gap (m).
object_position: [0.0, 0.0]
drop_height: 0.0005
# A touch sensor is active above this normal force (N).
touch_threshold: 0.0
# An object starting deeper than this (m) inside the table is an error in its model.
max_initial_penetration: 0.002
# null: all joints at 0 (clipped to range), the open hand above the table.
initial_hand_pose: null
# Egocentric camera on the forearm (forearm frame, m), pitched down at the palm's workspace.
camera_pos: [0.0, 0.2, 0.25]
camera_pitch_deg: 45.0
camera_fovy_deg: 70.0
affordance_splat_radius: 1
# absolute: an action in [-1, 1]^30 maps onto each actuator's range (the paper's, DAPG's); relative: it moves
# each actuator's target by action * relative_action_step * (range width) per control step (see
# dexvip.sim.task.TaskConfig).
action_mode: absolute
relative_action_step: 0.02
physics:
  # Supp. Table E (from DAPG): sliding, torsional, rolling friction on hand, object and table.
  friction: [1.0, 0.5, 0.01]
  wrist_damping: 0.5
  finger_damping: 0.05
  object_rotational_damping: 0.1
  object_mass: 1.0
  # GRAFF's ContactDB objects use condim 4 (sliding + torsional friction).
  object_condim: 4
  # MuJoCo's contact solver (the paper is silent): DAPG's Adroit model's, pyramidal cones and 20 noslip
  # iterations. env.physics.cone=elliptic env.physics.impratio=10 env.physics.noslip_iterations=0 holds
  # the oracle's grasps better and steps faster, but the quickstart did not learn under it (results/contact_solver.md).
  cone: pyramidal
  impratio: 1.0
  noslip_iterations: 20
# The simulator: composer (MuJoCo, the worlds stepped one after another on the CPU) or mjwarp (the same world
# on MuJoCo Warp, all worlds batched on one device; pip install -e ".[gpu]", obs=state and
# env.physics.noslip_iterations=0: MJWarp has no noslip solver; docs/gpu.md).
backend: composer
mjwarp:
  device: cpu
  # MJWarp's memory per world, fixed at start: contacts and constraint rows (a pyramidal contact of condim 4
  # takes 6 rows). A world past either ends its episode as diverged, as MuJoCo's full buffers do under composer.
  contacts_per_world: 256
  constraints_per_world: 1536
