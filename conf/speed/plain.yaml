# @package _global_
# No shortcut that changes results: DAPG's contact solver (20 noslip iterations) and TorchRL's reference PPO
# (GAE recomputed at every one of the agent's epochs).
speed:
  name: plain
