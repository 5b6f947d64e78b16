# @package _global_
# DAPG (Rajeswaran et al., RSS 2018), on PPO: behaviour cloning on the demonstrations, then policy gradient with
# the augmented term on them weighted lambda0 * lambda1^k * max A (k the DAPG iteration, max A the largest
# advantage of the iteration's samples); success reward only.
# Departures from the published form (written down here, as the comparison's protocol lists them):
# - PPO's clipped objective instead of natural policy gradient (every method of the comparison trains with it);
# - after cloning, the policy's std is the one every method starts with, not the demonstrated actions' (below);
# - the demonstrations are the scripted oracle's (dexvip.training.demos), not VR teleoperation;
# - the policy reads normalised observations, as every method's does, and the normaliser's statistics start from
#   the demonstrations' (so the cloned policy reads its inputs on the scale it was cloned on);
# - the augmented term is the mean negative log-likelihood of a demonstration minibatch as large as PPO's, and
#   max A the largest advantage of the batch standardised as PPO's term sees it.
defaults:
  - override /reward: succ

method:
  name: dapg
  # The reward it is defined with (the defaults above); another reward= makes the run a variant of it.
  reward: succ
  description: "DAPG: demonstration-augmented policy gradient"
  # The published lambda0 and lambda1.
  bc_weight_initial: 0.01
  bc_weight_decay: 0.95
  # A DAPG iteration as published: 200 trajectories of 200 steps. k counts these, not the 4,000-frame PPO
  # batches, so the term lives as long in frames as in the paper's sample count (lambda1^k: 0.60 at 400k frames,
  # 0.28 at 1M, 0.10 at 1.8M).
  dapg_iteration_frames: 40000
  # Behaviour-cloning pre-training, the published recipe (hand_dapg's job script and configs: mjrl's BC with the
  # mean squared error of the mean action, 5 epochs, batch 32, lr 1e-3).
  bc_pretrain_epochs: 5
  bc_pretrain_batch_size: 32
  bc_pretrain_lr: 1.0e-3
  # A departure: the published code then sets the policy's std to the demonstrated actions' (true here). Under
  # relative actions most of those are near 0 (the arm's targets move a little each step): measured on the
  # quickstart (seed 0), entropy -29.7 after cloning, approximate KL below 5e-5 per update and no success over
  # the first 212k frames: the policy never moved. So the std stays the one every method starts with.
  bc_std_from_demos: false
  # A demonstration file (format: dexvip.training.demos), or null: record the scripted oracle's on first use, in this
  # run's world and action mode, demos_per_object per object (those that lift the object are kept), cached
  # under ~/.cache/dexvip/demos/ (DEXVIP_CACHE). Objects without a lifting demonstration borrow the most
  # similar object's.
  demos: null
  demos_per_object: 25
