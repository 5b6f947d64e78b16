# Weights & Biases, offline by default (no network or account): sync later with `wandb sync`.
backend: wandb
project: dexvip
wandb_mode: offline
progress_bar: true
