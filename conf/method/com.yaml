# @package _global_
# CoM: hand–centre-of-mass distance instead of affordance, no pose prior
defaults:
  - override /reward: com

method:
  name: com
  # The reward it is defined with (the defaults above); another reward= makes the run a variant of it.
  reward: com
  description: "CoM: hand–centre-of-mass distance instead of affordance, no pose prior"
