# @package _global_
# The README's main job: CPU, a few objects, state observations, about 28 minutes on 2 cores,
# then a short evaluation and a summary.
#
# What makes it learn on a CPU budget (none of it simplifies the task: the open hand starts 19 cm above
# and behind the object, which stands on the table at a random yaw and weighs the paper's 1 kg):
# - objects: three generated stand-ins on which it learns in this budget (conf/objects/quick.yaml; on the
#   three real objects the oracle lifts most reliably, objects=quick_contactdb, it has not yet);
# - relative actions: each action moves the actuator targets by a small step, so the policy's Gaussian
#   noise is a random walk around the current pose instead of a jump across each joint's range, and
#   "close the fingers" or "raise the arm" is a constant action;
# - shaping=cpu (conf/shaping/cpu.yaml, the same for every method): R_lift (paid with the hand on the table
#   until 1.0M frames, then for a lift only), R_aff's grasp bonus near the affordance region, R_table, R_reach
#   and a 10% touch gate;
# - noise_schedule=success_every_object_deadline (conf/noise_schedule/success_every_object_deadline.yaml):
#   under noise=light or heavy, the noise starts once the policy grasps every object, and over 1.0-1.2M frames
#   at the latest (noise_schedule=full: the paper's, from the first frame);
# - the observation normaliser's statistics hold from 1.0M frames (collector.normalize_observations_until):
#   followed to the end, a few batches of failing episodes rescale hand_aff_dist enough to undo a grasping
#   policy, which under noise did not recover (results/noise_heavy.md, "A policy undone by its normaliser");
# - a KL-steered learning rate (agent.ppo.lr_schedule=adaptive, rl_games'; the paper's: constant);
# - two collector processes of 10 worlds each (one per core), and a PPO update on two threads while they wait;
# - two observations beyond the paper's: the actuator targets and the tracked affordance points;
# - observation normalisation, a learned action std starting at 0.5 (the paper's fixed unit variance
#   saturates half of the [-1, 1] action range with noise), a tanh-bounded mean, a larger learning rate
#   than the paper's 150M-frame 5e-5, and rewards scaled for the critic;
# - critic=asymmetric (conf/critic/asymmetric.yaml, the same for every method): the value reads the noise-free
#   state through the actor's encoder, fitted by the Huber loss, and an update stops once the policy has moved
#   0.1 in approximate KL (critic=paper: the paper's);
# - the evaluation after training scores the one of the run's last three checkpoints (1.4M, 1.6M, 1.8M frames)
#   of highest success on 10 validation episodes per object at other yaws (eval.select_from=3; the paper's:
#   the final policy, eval.select_from=1): late in training one run's success swings by 0.2-0.5 within 100k
#   frames, and one final policy evaluated at 0 where its checkpoint 200k frames earlier scored 85.
defaults:
  - override /objects: quick
  - override /obs: state
  - override /shaping: cpu
  - override /noise_schedule: success_every_object_deadline
  - override /critic: asymmetric

env:
  action_mode: relative
collector:
  total_frames: 1800000
  frames_per_batch: 4000
  workers: 2
  worlds_per_worker: 10
  update_threads: 2
  normalize_observations_until: 1000000
agent:
  model:
    # + the actuator targets (hidden state under relative actions) and the tracked affordance points (how
    # high the object is: what R_lift pays for).
    motor_inputs: [joint_pos, joint_vel, hand_aff_dist, touch, ctrl_target, aff_points]
    learned_std: true
    init_std: 0.5
    bounded_mean: true
  ppo:
    lr: 1.0e-4
    minibatches: 4
    reward_scale: 0.02
    lr_schedule: adaptive
checkpoint_interval: 200000
checkpoints_kept: 3
eval:
  select_from: 3
