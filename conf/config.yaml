# dexvip's root config. Each group is a folder here; pick an option with `group=option` on the command line.
defaults:
  - base_config
  - env: adroit_table
  - obs: state
  - objects: quick
  # Which object each training episode gets.
  - object_sampling: uniform
  - noise: none
  # After the noise: how it starts in training (the paper's full noise, or a curriculum).
  - noise_schedule: full
  - reward: full
  # After the groups it sets: a method chooses the reward unless the command line does.
  - method: dexvip
  # After the method: the same shaping terms whatever the method's reward.
  - shaping: none
  - agent: ppo
  # After the agent: what the critic reads and how far one update may move the policy.
  - critic: paper
  - collector: cpu
  # After the physics and the agent: shortcuts that change results for cheaper frames (speed=fast).
  - speed: plain
  - logger: csv
  - priors: bundled
  - eval: paper
  # This file's own values, then the experiment preset, which may override them (e.g. checkpoint_interval).
  - _self_
  - experiment: quickstart

seed: 0
device: cpu
# true: continue this run dir's checkpoints/last.pt (an error if there is none); auto: continue it if there is
# one, else start a new run (a sweep job requeued or started for the first time); false: a new run.
resume: false
# A checkpoint of another run (its checkpoints/last.pt or frames_<n>.pt) whose weights, optimiser state (an
# adapted learning rate too) and observation statistics a new run starts from, e.g. a noise-free policy trained
# on under noise=heavy; the new run counts its frames from 0 and draws its own random numbers (seed). A run that
# resumes its own checkpoint ignores it. null: from scratch.
init_from: null
# A checkpoint (checkpoints/last.pt) at every multiple of this many collected frames, and at the end.
checkpoint_interval: 100000
# Also keep the newest k periodic checkpoints under their frame counts (checkpoints/frames_<n>.pt; 0: none),
# e.g. for eval.select_from.
checkpoints_kept: 0

hydra:
  run:
    dir: outputs/runs/${now:%Y-%m-%d}/${now:%H-%M-%S}
  sweep:
    dir: outputs/sweeps/${now:%Y-%m-%d}/${now:%H-%M-%S}
    # The job number, not a time or id: a requeued job resumes in its own folder.
    subdir: ${hydra.job.num}
  job:
    chdir: false
  callbacks:
    # Through a submitit launcher (hydra/launcher=slurm, submitit_local, ...), every job gets resume=auto unless
    # the command line sets resume: a job requeued after a preemption or near its time limit continues its
    # checkpoint (src/dexvip/training/cluster.py).
    resume_auto_under_submitit:
      _target_: dexvip.training.cluster.ResumeAutoUnderSubmitit
