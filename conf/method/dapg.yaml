# @package _global_
# DAPG (Rajeswaran et al. 2018): PPO plus a behaviour-cloning term on demonstrations, weighted
# bc_weight_initial * bc_weight_decay^k at iteration k; success reward only. Record the demonstrations
# first: python -m dexvip.demos record (see its docstring for the file format).
defaults:
  - override /reward: succ

method:
  name: dapg
  description: "DAPG: demonstration-augmented policy gradient"
  bc_weight_initial: 0.1
  bc_weight_decay: 0.95
  # Optional behaviour-cloning pre-training (gradient steps), as DAPG does before its RL phase.
  bc_pretrain_steps: 0
  demos: ${oc.env:DEXVIP_ASSETS,assets}/demos/oracle_demos.npz
