# python -m dexvip.evaluate checkpoint=<run>/checkpoints/last.pt [episodes_per_object=N] [noise=none] ...
# The run's own config (env, objects, model, noise, protocol) comes from the checkpoint; this file holds only
# the evaluation's settings. Metric definitions: dexvip.evaluation.metrics.
defaults:
  - evaluate_schema
  # null: the noise the run was trained with; noise=none|light|heavy evaluates under another.
  - noise: null
  # null: the protocol constants the run was configured with (cfg.eval); eval=paper: conf/eval/paper.yaml
  # (select a group before overriding one of its fields: eval=paper eval.success_window=40).
  - eval: null
  # null: the run's own objects; a conf/objects option (objects=heldout_contactdb: the ContactDB objects
  # outside quick_contactdb) evaluates on that set instead, into <run>/eval-<set>, and the results name the
  # objects never trained on.
  - objects: null
  - _self_

# One checkpoint, or a sweep dir whose every run is evaluated: the checkpoint its evaluation after training chose
# (<run>/eval/selection.json), else its checkpoints/last.pt.
checkpoint: null
sweep: null
# The trained actor's action: mean (its Gaussian's mean, the deterministic policy) or sample (drawn from the
# Gaussian as in training, seeded per batch of episodes). Scripted policies ignore it.
action: mean
# null: the protocol's (eval.episodes_per_object, 100 in the paper).
episodes_per_object: null
# Evaluate only these objects of the run's set (empty: all).
only_objects: []
# null: <run>/eval beside the checkpoint's run dir (<run>/eval-<set> with objects=<option>).
out_dir: null
# Refuse a checkpoint trained with another observation setup (state|visual); null accepts any.
expected_obs: null
seed: 0
# Worlds stepped together in one process (one TorchRL step for all), and worker processes (null: eval.workers).
worlds: 10
workers: null
# Run the stability test (six 1 N pushes after the episode); false skips it (Stability is then NaN).
stability: true
# Priors file for the Posture metric (null: the run's priors.path).
priors_file: null

video:
  # Record the first k episodes of each object as mp4 in <out>/videos (third-person camera).
  episodes_per_object: 0
  height: 240
  width: 320
  fps: 50
  every: 2

robustness:
  # Supp. E.2: object mass 0.5-1.5 kg x scale 0.8-1.2 of the training size.
  enabled: false
  masses: [0.5, 0.75, 1.0, 1.25, 1.5]
  scales: [0.8, 0.9, 1.0, 1.1, 1.2]
  episodes_per_object: 10

# No run dir, no .hydra folder, no log file: the results go to out_dir. Warnings (and dexvip's info) to stderr.
hydra:
  run:
    dir: .
  output_subdir: null
  job_logging:
    version: 1
    formatters:
      simple:
        format: "%(levelname)s %(name)s: %(message)s"
    handlers:
      console:
        class: logging.StreamHandler
        formatter: simple
        stream: ext://sys.stderr
    root:
      level: WARNING
      handlers: [console]
    disable_existing_loggers: false
