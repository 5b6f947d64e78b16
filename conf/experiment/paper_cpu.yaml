# @package _global_
# The paper's settings (conf/experiment/paper.yaml) with only the scale changed for 2 CPU cores: three objects,
# the quickstart's frames, and two collector processes of ten worlds. Nothing else departs from the paper, so
# `diff conf/experiment/paper_cpu.yaml conf/experiment/quickstart.yaml` shows everything the quickstart adds to
# learn within this budget. At this scale it is not expected to learn: it is the baseline the quickstart's
# departures are measured against.
defaults:
  - paper
  - override /objects: quick

collector:
  total_frames: 1800000
  frames_per_batch: 4000
  workers: 2
  worlds_per_worker: 10
checkpoint_interval: 200000
