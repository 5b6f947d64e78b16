# The affordance model (paper Sec. 3.2): python -m dexvip.affordance generate|train|evaluate|score [overrides]
#   generate: render the dataset (dataset.path) from the world's egocentric camera at each episode's start
#   train:    train the network on every object at the training yaws (train.checkpoint)
#   evaluate: IoU of train.checkpoint at the held-out yaws, and of one model per object fold on its held-out
#             objects (out_dir/results.json and README.md)
#   score:    IoU of train.checkpoint on every frame of dataset.path (out_dir/score.json and README.md)
# The paper gives GRAFF's network and no settings for it: every value below is this project's choice.
defaults:
  - affordance_schema
  - env: adroit_table
  - obs: visual        # obs.image_size sets the frames' resolution
  - objects: contactdb
  - _self_

seed: 0
out_dir: outputs/affordance

dataset:
  path: outputs/affordance/dataset.npz
  yaws_per_object: 24          # evenly spaced over env.yaw_range_deg
  light_scales: [0.8, 1.0, 1.2]  # factors on the world's light intensities, one sample per yaw and factor
  hand_jitter: 0.03            # uniform jitter of each hand joint at the start pose, fraction of its range

model:
  channels: [8, 16, 32]        # U-Net level widths; obs.image_size divisible by 2 ** (levels - 1)
  max_depth: 2.0               # m: depth is clipped to this and scaled by it

train:
  epochs: 15
  batch_size: 32
  lr: 0.001
  max_pos_weight: 20.0         # cap of the affordance pixels' loss weight (negatives / positives)
  held_out_yaw_every: 4        # yaw indices 0, 4, 8, ... are never trained on
  folds: 4                     # object folds of the held-out-object score (object i in fold i % folds)
  threads: 1                   # torch threads
  checkpoint: outputs/affordance/model.pt

hydra:
  run:
    dir: ${out_dir}
  output_subdir: null
  job:
    chdir: false
