# @package _global_
# The method comparison (results/compare/PROTOCOL.md): the main job's world, shaping, agent and budget for every
# method, with an evaluation fixed before any of its runs. bench/compare.sh runs every row over its seeds,
# resumably, then the held-out evaluation and the report.
#
# Beyond the main job (conf/experiment/quickstart.yaml, whose additions to the paper it keeps):
# - every run resumes in place (a sweep interrupted on a cluster or a laptop is rerun as it is);
# - the paper's protocol on 20 test episodes per object (not 100) at yaws spread over [0°, 180°], on the one of
#   the last three checkpoints of highest success on 10 validation episodes per object (the quickstart's
#   eval.select_from=3);
# - run folders named for method, reward, noise, noise schedule and seed, so that every row of the protocol
#   has its own folder and a restarted sweep resumes each in place.
defaults:
  - quickstart

resume: auto
eval:
  after_training_episodes_per_object: 20
  selection_episodes_per_object: 10

hydra:
  sweep:
    dir: outputs/sweeps/compare
    subdir: ${method.name}-${reward.name}-noise_${noise.name}-${noise_schedule.name}-seed${seed}
