# @package _global_
# CoM: hand–centre-of-mass distance instead of affordance, no pose prior
defaults:
  - override /reward: com

method:
  name: com
  description: "CoM: hand–centre-of-mass distance instead of affordance, no pose prior"
