# Needs the optional extra: pip install -e '.[tensorboard]'.
backend: tensorboard
project: dexvip
wandb_mode: offline
progress_bar: true
