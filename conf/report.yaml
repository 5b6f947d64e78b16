# python -m dexvip.report dirs=[<sweep or run dir>,...] [out_dir=<dir>] [reference=dexvip]
# python -m dexvip.report tables=<a report's folder> [out_dir=<dir>]: the same report from the compact tables it
# wrote beside itself (runs.json, episodes.csv, training.csv, final_poses.npz), without the run folders.
defaults:
  - report_schema
  - _self_

# Run dirs (metrics.jsonl and/or eval/ from python -m dexvip.evaluate) or sweep dirs holding runs at any depth.
dirs: []
# A folder of a report's compact tables, instead of dirs.
tables: null
# null: <first dir>/report
out_dir: null
# The method compared with the others (null: dexvip if present, else the first group).
reference: null
# Priors file for the TSNE's human and target poses (null: the runs' priors.path).
priors_file: null
# The scripted oracle's evaluation (its results.json, python -m dexvip.evaluation.oracle), shown as the
# reference for Functionality and Posture, e.g. results/oracle/metrics/results.json (null: <out_dir>/oracle/results.json
# if there is one, else no oracle section).
oracle_results: null
# Bootstrap intervals: coverage, resamples, generator seed (also the TSNE's).
confidence: 0.95
resamples: 2000
seed: 0
tsne_perplexity: 30.0

# No run dir, no .hydra folder, no log file. Warnings to stderr.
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
