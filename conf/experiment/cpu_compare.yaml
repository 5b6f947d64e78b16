# @package _global_
# The method comparison at CPU scale (results/cpu_compare/README.md): the quickstart's world, shaping and
# agent for every method, with a budget and an evaluation fixed before any of its runs.
# Run every method, the ablation and heavy noise over three seeds, resumably: bench/cpu_compare.sh
#
# Beyond the quickstart (conf/experiment/quickstart.yaml, whose additions to the paper it keeps):
# - 1.2M frames a run: the quickstart's training success reaches its plateau by 1.0-1.2M (two seeds);
# - a checkpoint every 100k frames, the newest three kept, and the evaluated policy the one of these three of
#   highest success on 10 validation episodes per object at yaws between the test yaws (eval.select_from):
#   the quickstart's success fluctuates by 0.1-0.3 between 100k-frame windows late in training;
# - the paper's protocol on 20 test episodes per object (not 100) at yaws spread over [0°, 180°];
# - run folders named for method, reward, noise and seed, so a restarted sweep resumes each in place;
# - the paper's full noise from the first frame (noise_schedule=full), as the protocol was fixed before the
#   quickstart's noise curriculum existed;
# - the paper's critic and update (critic=paper), a constant learning rate and the normaliser's statistics
#   followed to the end, for the same reason.
defaults:
  - quickstart
  - override /noise_schedule: full
  - override /critic: paper

collector:
  total_frames: 1200000
  normalize_observations_until: null
agent:
  ppo:
    lr_schedule: constant
checkpoint_interval: 100000
checkpoints_kept: 3
resume: auto
eval:
  after_training_episodes_per_object: 20
  select_from: 3
  selection_episodes_per_object: 10

hydra:
  sweep:
    dir: outputs/sweeps/cpu_compare
    subdir: ${method.name}-${reward.name}-noise_${noise.name}-seed${seed}
