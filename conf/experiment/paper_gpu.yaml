# @package _global_
# The paper's settings (conf/experiment/paper.yaml: all 27 objects, 150M frames, its PPO constants) on one GPU:
# the worlds on MuJoCo Warp, batched on the GPU with the policy and the update (env.backend=mjwarp,
# docs/gpu.md; pip install -e ".[gpu]" and a CUDA build of torch). Departures from the paper, each forced by
# the batched backend or by keeping the update's statistics at the larger batch:
# - obs=state: the backend has state observations only (no egocentric RGB-D, so no affordance model either:
#   the objects' own affordance points, obs.affordance=ground_truth);
# - env.physics.noslip_iterations=0: MJWarp has no noslip solver (the composer default runs 20 iterations);
# - 1280 worlds in one process (the paper: 16 workers x 4 worlds): a batch is one 200-step episode of every
#   world, 256000 frames (the paper: 64000);
# - 16 minibatches (the paper: 4): each minibatch keeps the paper's 16000 frames, and with its 4 epochs the
#   update takes one gradient step per 4000 frames as the paper's does, so the learning rate stays the paper's
#   5e-5 (a minibatch 4x larger would call for a larger rate; this keeps the optimisation per frame unchanged).
defaults:
  - paper
  - override /obs: state

obs:
  affordance: ground_truth
env:
  backend: mjwarp
  mjwarp:
    device: cuda
  physics:
    noslip_iterations: 0
device: cuda
collector:
  total_frames: 150000000
  frames_per_batch: 256000
  workers: 1
  worlds_per_worker: 1280
agent:
  ppo:
    minibatches: 16
checkpoint_interval: 1000000
