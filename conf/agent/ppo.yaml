# Actor-critic (paper Sec. 3.1, 4) and PPO (paper; GRAFF's training scripts).
model:
  cnn_channels: [32, 64, 32]
  cnn_kernels: [8, 4, 3]
  cnn_strides: [4, 2, 1]
  visual_embedding: 512
  motor_hidden: [512, 512]
  # f_M's inputs (the paper's); also available: ctrl_target (actuator targets), aff_points (tracked
  # affordance points, world frame).
  motor_inputs: [joint_pos, joint_vel, hand_aff_dist, touch]
  head_hidden: []
  # The paper's policy: a unit-variance Gaussian with a learned mean.
  learned_std: false
  init_std: 1.0
  # true: the mean passes through a tanh, staying inside the [-1, 1] action box.
  bounded_mean: false
  # observed: the critic shares the actor's encoder and observations (the paper). true_state: a critic of
  # its own (same architecture) over the noise-free values of the noised observations (an asymmetric
  # actor-critic; the actor, and so the evaluated policy, still sees the noise). true_state_shared_encoder:
  # the paper's shared encoder (same parameters), run a second time over those noise-free values for the
  # value; without noise it is the paper's critic, bit for bit.
  critic_inputs: observed
ppo:
  gamma: 0.99
  lmbda: 0.95
  clip_epsilon: 0.2
  epochs: 4
  minibatches: 4
  lr: 5.0e-5
  # constant (the paper's); linear: the update after f of the run's total_frames uses lr * (1 - f/total),
  # falling to 0 by the end (CleanRL's and TorchRL's reference PPO anneal it so); adaptive (rl_games'; the
  # dexterous hands of IsaacGymEnvs): after an update of mean approximate KL above 2 * lr_kl_target the rate
  # is divided by lr_factor, below lr_kl_target / 2 multiplied by it, kept between lr_min and lr.
  lr_schedule: constant
  lr_kl_target: 0.016
  lr_factor: 1.5
  lr_min: 1.0e-6
  entropy_coeff: 0.001
  critic_coeff: 0.5
  max_grad_norm: 0.5
  normalize_advantage: true
  # true: GAE is recomputed with the current critic at every epoch (TorchRL's reference PPO); false: once per
  # batch, before the first epoch (CleanRL's).
  advantage_per_epoch: true
  reward_scale: 1.0
  # null (the paper's): every planned minibatch step. A number: an update ends at the first minibatch (after the
  # first) whose approximate KL divergence from the collecting policy exceeds it, without that step.
  max_kl: null
  # The critic's loss to the GAE value target: l2 (the paper's and CleanRL's squared error) or smooth_l1 (the
  # Huber loss, threshold 1 in scaled-return units; TorchRL's default): with a shared encoder its gradient on
  # large value errors does not outgrow the actor's.
  critic_loss: l2
