backend: csv
project: dexvip
wandb_mode: offline
progress_bar: true
