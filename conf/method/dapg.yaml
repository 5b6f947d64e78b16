# @package _global_
# DAPG (Rajeswaran et al. 2018): PPO plus a behaviour-cloning term on demonstrations, weighted
# bc_weight_initial * bc_weight_decay^k at iteration k; success reward only.
defaults:
  - override /reward: succ

method:
  name: dapg
  # The reward it is defined with (the defaults above); another reward= makes the run a variant of it.
  reward: succ
  description: "DAPG: demonstration-augmented policy gradient"
  bc_weight_initial: 0.1
  bc_weight_decay: 0.95
  # Optional behaviour-cloning pre-training (gradient steps), as DAPG does before its RL phase.
  bc_pretrain_steps: 0
  # A demonstration file (format: dexvip.demos), or null: record the scripted oracle's on first use, in this
  # run's world and action mode, demos_per_object per object (those that lift the object are kept), cached
  # under ~/.cache/dexvip/demos/ (DEXVIP_CACHE). Objects without a lifting demonstration borrow the most
  # similar object's.
  demos: null
  demos_per_object: 25
