# @package _global_
# Behaviour cloning alone: DAPG's first phase and no reinforcement learning, the baseline DAPG must beat.
# The same demonstrations, normaliser start and pre-training as method=dapg; the cloned policy is evaluated.
defaults:
  - override /reward: succ

method:
  name: bc
  # The reward its evaluation reports (it trains on none).
  reward: succ
  description: "BC: behaviour cloning on the oracle's demonstrations, no reinforcement learning"
  policy_gradient: false
  bc_pretrain_epochs: 5
  bc_pretrain_batch_size: 32
  bc_pretrain_lr: 1.0e-3
  bc_std_from_demos: false
  demos: null
  demos_per_object: 25
