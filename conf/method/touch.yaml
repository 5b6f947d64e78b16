# @package _global_
# Touch: +1 at 30% touch, no pose supervision
defaults:
  - override /reward: touch

method:
  name: touch
  # The reward it is defined with (the defaults above); another reward= makes the run a variant of it.
  reward: touch
  description: "Touch: +1 at 30% touch, no pose supervision"
