# @package _global_
# GRAFF: affordance reward, no pose prior
defaults:
  - override /reward: aff

method:
  name: graff
  description: "GRAFF: affordance reward, no pose prior"
