seed: 2
device: cpu
resume: auto
init_from: null
checkpoint_interval: 200000
checkpoints_kept: 3
env:
  episode_steps: 200
  control_timestep: 0.01
  physics_timestep: 0.002
  yaw_range_deg:
  - 0.0
  - 180.0
  object_position:
  - 0.0
  - 0.0
  drop_height: 0.0005
  touch_threshold: 0.0
  max_initial_penetration: 0.002
  initial_hand_pose: null
  camera_pos:
  - 0.0
  - 0.2
  - 0.25
  camera_pitch_deg: 45.0
  camera_fovy_deg: 70.0
  affordance_splat_radius: 1
  action_mode: relative
  relative_action_step: 0.02
  physics:
    friction:
    - 1.0
    - 0.5
    - 0.01
    wrist_damping: 0.5
    finger_damping: 0.05
    object_rotational_damping: 0.1
    object_mass: 1.0
    object_condim: 4
    cone: pyramidal
    impratio: 1.0
    noslip_iterations: 20
obs:
  name: state
  visual: false
  image_size: 64
  affordance: ground_truth
  affordance_model: null
objects:
  set: quick
  names: []
  contactdb_dirs: []
  mesh_files: []
  keep_frame: false
noise:
  name: none
  proprio_std: 0.0
  action_std: 0.0
  pixel_amplitude: 0
  tracking_std: 0.0
  freeze_frames: 0
  freeze_prob: 0.0
  ramp_frames: null
  ramp_success:
  - 0.1
  - 0.3
  ramp_success_episodes: 200
  ramp_success_every_object: true
  ramp_success_deadline:
  - 1000000
  - 1200000
noise_schedule:
  name: success_every_object_deadline
object_sampling:
  name: uniform
  episodes: 100
  smoothing: 0.5
reward:
  name: full
  succ: 1.0
  aff: 1.0
  pose: 1.0
  touch: 1.0
  com: 0.0
  lift: 20.0
  lift_height: 0.1
  table: 1.0
  table_while_grasped: false
  aff_threshold: 0.0
  aff_distance_cap: 0.5
  touch_fraction_threshold: 0.1
  pose_weights:
    wrist: 1.0
    knuckle: 0.75
    middle: 0.5
    distal: 0.25
shaping:
  name: cpu
method:
  name: dexvip
  reward: full
  description: 'DexVIP: affordance, touch and the hand-pose prior from video'
  bc_weight_initial: 0.0
  bc_weight_decay: 1.0
  bc_pretrain_steps: 0
  demos: null
  demos_per_object: 25
agent:
  model:
    cnn_channels:
    - 32
    - 64
    - 32
    cnn_kernels:
    - 8
    - 4
    - 3
    cnn_strides:
    - 4
    - 2
    - 1
    visual_embedding: 512
    motor_hidden:
    - 512
    - 512
    motor_inputs:
    - joint_pos
    - joint_vel
    - hand_aff_dist
    - touch
    - ctrl_target
    - aff_points
    head_hidden: []
    learned_std: true
    init_std: 0.5
    bounded_mean: true
    critic_inputs: true_state_shared_encoder
  ppo:
    gamma: 0.99
    lmbda: 0.95
    clip_epsilon: 0.2
    epochs: 4
    minibatches: 4
    lr: 0.0001
    entropy_coeff: 0.001
    critic_coeff: 0.5
    max_grad_norm: 0.5
    normalize_advantage: true
    advantage_per_epoch: true
    reward_scale: 0.02
    max_kl: 0.1
    critic_loss: l2
    lr_schedule: adaptive
    lr_kl_target: 0.016
    lr_factor: 1.5
    lr_min: 1.0e-06
collector:
  total_frames: 1800000
  frames_per_batch: 4000
  workers: 2
  worlds_per_worker: 10
  normalize_observations: true
  normalize_observations_until: 1000000
  update_threads: 2
  physics_threads: 1
  backend: processes
  address: null
  num_cpus: 1.0
  memory_gb: null
critic:
  name: asymmetric
speed:
  name: plain
logger:
  backend: csv
  project: dexvip
  wandb_mode: offline
  progress_bar: true
priors:
  path: ${oc.env:DEXVIP_ASSETS,assets}/priors/priors.json
eval:
  episodes_per_object: 100
  success_window: 50
  perturbation_force: 1.0
  perturbation_steps: 50
  functionality_threshold: 0.03
  posture_scale_deg: 45.0
  workers: 1
  after_training: true
  after_training_episodes_per_object: 20
  select_from: 3
  selection_episodes_per_object: 10
