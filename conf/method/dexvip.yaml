# @package _global_
# DexVIP: affordance, touch and the hand-pose prior from video
defaults:
  - override /reward: full

method:
  name: dexvip
  description: "DexVIP: affordance, touch and the hand-pose prior from video"
