# @package _global_
# GRAFF: affordance reward, no pose prior
defaults:
  - override /reward: aff

method:
  name: graff
  # The reward it is defined with (the defaults above); another reward= makes the run a variant of it.
  reward: aff
  description: "GRAFF: affordance reward, no pose prior"
