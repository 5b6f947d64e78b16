# @package _global_
# DexVIP: affordance, touch and the hand-pose prior from video
defaults:
  - override /reward: full

method:
  name: dexvip
  # The reward it is defined with (the defaults above); another reward= makes the run a variant of it.
  reward: full
  description: "DexVIP: affordance, touch and the hand-pose prior from video"
