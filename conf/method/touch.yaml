# @package _global_
# Touch: +1 at 30% touch, no pose supervision
defaults:
  - override /reward: touch

method:
  name: touch
  description: "Touch: +1 at 30% touch, no pose supervision"
