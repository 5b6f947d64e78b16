# @package _global_
# Ours, not the paper's: cheaper frames at a change of results, the same for every method.
# - env.physics.noslip_iterations=0: MuJoCo's solver without DAPG's noslip post-pass (the physics alone steps
#   ~1.3x faster; grasped objects may slip a little more);
# - agent.ppo.epochs=2 instead of 4: half the PPO update's arithmetic per frame;
# - agent.ppo.advantage_per_epoch=false: GAE once per batch (CleanRL's PPO) instead of at every epoch.
# Measured: docs/benchmarks.md ("Cheaper frames").
speed:
  name: fast
env:
  physics:
    noslip_iterations: 0
agent:
  ppo:
    epochs: 2
    advantage_per_epoch: false
