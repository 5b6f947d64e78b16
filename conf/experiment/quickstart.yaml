# @package _global_
# The README's main job: CPU, a few objects, state observations, about 30 minutes on 2 cores,
# then a short evaluation and a summary.
#
# What makes it learn on a CPU budget (none of it simplifies the task): 20 worlds stepped in one process
# (TorchRL's per-step cost shared by 20 worlds), observation normalisation, a learned action std that
# starts at 0.5 (the paper's fixed unit variance saturates half of the [-1, 1] action range with noise)
# and a tanh-bounded mean (outside the box the env clips and the mean drifts unchecked),
# a larger learning rate than the paper's 150M-frame 5e-5, and rewards scaled for the critic (episode
# returns of hundreds otherwise dominate the encoder it shares with the actor).
defaults:
  - override /objects: quick
  - override /obs: state

collector:
  total_frames: 1500000
  frames_per_batch: 4000
  # One process stepping 20 worlds: on 2 cores TorchRL's ParallelEnv spin-waits on its workers and 2 worker
  # processes measured slower than 1 (bench/train_speed.py).
  workers: 1
  worlds_per_worker: 20
agent:
  model:
    learned_std: true
    init_std: 0.5
    bounded_mean: true
  ppo:
    lr: 1.0e-4
    minibatches: 4
    reward_scale: 0.05
checkpoint_interval: 200000
