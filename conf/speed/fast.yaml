# @package _global_
# Ours, not the paper's: cheaper frames at a change of results, the same for every method.
# - env.physics.noslip_iterations=0: MuJoCo's solver without DAPG's noslip post-pass (the physics alone steps
#   ~1.3x faster; grasped objects may slip a little more);
# - agent.ppo.advantage_per_epoch=false: GAE once per batch (CleanRL's PPO) instead of at every epoch.
# The PPO epochs stay at 4: with 2 (and the two above) the quickstart learned far slower per frame
# (docs/benchmarks.md, "Cheaper frames").
speed:
  name: fast
env:
  physics:
    noslip_iterations: 0
agent:
  ppo:
    advantage_per_epoch: false
