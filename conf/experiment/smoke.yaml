# @package _global_
# Seconds, for tests: one object, a few hundred frames, one worker, a tiny evaluation.
defaults:
  - override /objects: smoke
  - override /obs: state

env:
  episode_steps: 50
collector:
  total_frames: 400
  frames_per_batch: 200
  workers: 1
  worlds_per_worker: 2
agent:
  model:
    motor_hidden: [64, 64]
  ppo:
    epochs: 2
    minibatches: 2
checkpoint_interval: 200
logger:
  progress_bar: false
eval:
  after_training_episodes_per_object: 1
  success_window: 10
  perturbation_steps: 5
