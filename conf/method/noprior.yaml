# @package _global_
# No prior: grasp success only
defaults:
  - override /reward: succ

method:
  name: noprior
  # The reward it is defined with (the defaults above); another reward= makes the run a variant of it.
  reward: succ
  description: "No prior: grasp success only"
