# @package _global_
# No prior: grasp success only
defaults:
  - override /reward: succ

method:
  name: noprior
  description: "No prior: grasp success only"
