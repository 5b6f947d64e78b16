"""``python -m dexvip.affordance generate|train|evaluate|score [hydra overrides]`` on ``conf/affordance.yaml``.

generate  render the dataset to ``dataset.path``
train     train the network on every object at the training yaws, write ``train.checkpoint``
evaluate  IoU of ``train.checkpoint`` at the held-out yaws, and, per object, of the fold model that never saw
          the object; writes ``<out_dir>/results.json`` and ``<out_dir>/README.md``. Last line:
          ``affordance iou_unseen_yaws=<x> iou_unseen_objects=<x>``
score     IoU of ``train.checkpoint`` on every frame of ``dataset.path`` (e.g. a dataset of objects it was not
          trained on); writes ``<out_dir>/score.json`` and ``<out_dir>/README.md``. Last line:
          ``affordance iou=<x>``
"""

from __future__ import annotations

import dataclasses
import json
import sys
import time
from pathlib import Path

from omegaconf import MISSING, OmegaConf

from dexvip import config, paths, validation

COMMANDS = ("generate", "train", "evaluate", "score")


@dataclasses.dataclass
class DatasetConfig:
    path: str = MISSING
    yaws_per_object: int = MISSING
    light_scales: list[float] = MISSING
    hand_jitter: float = MISSING


@dataclasses.dataclass
class ModelConfig:
    channels: list[int] = MISSING
    max_depth: float = MISSING


@dataclasses.dataclass
class TrainConfig:
    epochs: int = MISSING
    batch_size: int = MISSING
    lr: float = MISSING
    max_pos_weight: float = MISSING
    held_out_yaw_every: int = MISSING
    folds: int = MISSING
    threads: int = MISSING
    checkpoint: str = MISSING


@dataclasses.dataclass
class AffordanceRunConfig:
    """Schema of ``conf/affordance.yaml``: the world (env, obs, objects groups), the dataset, the network and
    its training."""

    env: config.EnvConfig = dataclasses.field(default_factory=config.EnvConfig)
    obs: config.ObsConfig = dataclasses.field(default_factory=config.ObsConfig)
    objects: config.ObjectsConfig = dataclasses.field(default_factory=config.ObjectsConfig)
    dataset: DatasetConfig = dataclasses.field(default_factory=DatasetConfig)
    model: ModelConfig = dataclasses.field(default_factory=ModelConfig)
    train: TrainConfig = dataclasses.field(default_factory=TrainConfig)
    seed: int = 0
    out_dir: str = MISSING


# The affordance config's numeric fields and their ranges, checked as the run config's are (dexvip.validation).
LIMITS = {
    "seed": validation.SEED,
    "dataset.yaws_per_object": validation.at_least(1),
    "dataset.light_scales": validation.each(validation.above(0), nonempty=True),
    "dataset.hand_jitter": validation.within(0, 0.5),
    "model.channels": validation.each(validation.at_least(1), nonempty=True),
    "model.max_depth": validation.above(0),
    "train.epochs": validation.at_least(1),
    "train.batch_size": validation.at_least(1),
    "train.lr": validation.above(0),
    "train.max_pos_weight": validation.at_least(1),
    "train.held_out_yaw_every": validation.at_least(2),
    "train.folds": validation.at_least(2),
    "train.threads": validation.at_least(1),
}


def image_halves_at_every_level(cfg) -> str | None:
    """The U-Net halves the image once per level below the first."""
    factor = 2 ** (len(cfg.model.channels) - 1)
    if cfg.obs.image_size % factor:
        return f"obs.image_size={cfg.obs.image_size}: must be divisible by 2 ** (len(model.channels) - 1) = {factor}"
    return None


def world_is_visual(cfg) -> str | None:
    if not cfg.obs.visual:
        return f"obs={cfg.obs.name}: the affordance model needs a visual world (obs=visual)"
    return None


def check(cfg) -> None:
    """One-line errors for values out of range (``dexvip.validation.check``)."""
    validation.check(cfg, LIMITS, [image_halves_at_every_level, world_is_visual])


def train_settings(cfg):
    from dexvip.affordance.training import TrainSettings

    t = cfg.train
    return TrainSettings(int(t.epochs), int(t.batch_size), float(t.lr), float(t.max_pos_weight))


def generate(cfg) -> None:
    from dexvip.affordance.dataset import DatasetSettings, generate, save_dataset, settings_dict

    d = cfg.dataset
    settings = DatasetSettings(int(d.yaws_per_object), tuple(float(s) for s in d.light_scales), float(d.hand_jitter))
    start = time.perf_counter()
    arrays = generate(cfg.env, cfg.obs, cfg.objects, settings, int(cfg.seed))
    generation = {"settings": settings_dict(settings), "seed": int(cfg.seed), "image_size": int(cfg.obs.image_size),
                  "objects": OmegaConf.to_container(cfg.objects, enum_to_str=True),
                  "env": OmegaConf.to_container(cfg.env, enum_to_str=True)}
    save_dataset(Path(d.path), arrays, generation)
    share = 100.0 * arrays["mask"].mean()
    print(f"{len(arrays['rgb'])} frames of {len(arrays['object_names'])} objects in "
          f"{time.perf_counter() - start:.0f} s -> {d.path} (affordance pixels {share:.1f}%)")


def train(cfg) -> None:
    import torch

    from dexvip.affordance.dataset import load_dataset
    from dexvip.affordance.model import save_model
    from dexvip.affordance.training import train_model, training_indices

    torch.set_num_threads(int(cfg.train.threads))
    arrays, meta = load_dataset(cfg.dataset.path)
    indices = training_indices(arrays, int(cfg.train.held_out_yaw_every))
    model, losses = train_model(arrays, indices, list(cfg.model.channels), float(cfg.model.max_depth),
                                train_settings(cfg), int(cfg.seed), log=print)
    metadata = {"dataset": str(cfg.dataset.path), "dataset_config": meta["config"], "samples": len(indices),
                "train": OmegaConf.to_container(cfg.train), "seed": int(cfg.seed), "losses": losses,
                "code_version": paths.code_version()}
    save_model(model, cfg.train.checkpoint, metadata)
    print(f"trained on {len(indices)} frames -> {cfg.train.checkpoint}")


def evaluate(cfg) -> None:
    import torch

    from dexvip.affordance.dataset import load_dataset
    from dexvip.affordance.model import load_model
    from dexvip.affordance.training import (
        mean,
        object_folds,
        per_object_iou,
        predict,
        train_model,
        training_indices,
        unseen_yaw_indices,
    )

    torch.set_num_threads(int(cfg.train.threads))
    model, _ = load_model(cfg.train.checkpoint)
    arrays, _ = load_dataset(cfg.dataset.path)
    every = int(cfg.train.held_out_yaw_every)
    unseen = unseen_yaw_indices(arrays, every)
    unseen_yaws = per_object_iou(arrays, unseen, predict(model, arrays["rgb"][unseen], arrays["depth"][unseen]))
    unseen_objects: dict[str, float] = {}
    for fold, held_out in enumerate(object_folds(arrays, int(cfg.train.folds))):
        print(f"fold {fold + 1}/{cfg.train.folds}: held out " + ", ".join(str(arrays["object_names"][i]) for i in held_out))
        fold_model, _ = train_model(arrays, training_indices(arrays, every, held_out), list(cfg.model.channels),
                                    float(cfg.model.max_depth), train_settings(cfg), int(cfg.seed))
        rows = [i for i in range(len(arrays["object_index"])) if arrays["object_index"][i] in held_out]
        unseen_objects.update(per_object_iou(arrays, rows, predict(fold_model, arrays["rgb"][rows], arrays["depth"][rows])))
    results = {"checkpoint": str(cfg.train.checkpoint), "dataset": str(cfg.dataset.path), "code_version": paths.code_version(),
               "iou_unseen_yaws": unseen_yaws, "iou_unseen_objects": unseen_objects,
               "mean_iou_unseen_yaws": mean(unseen_yaws), "mean_iou_unseen_objects": mean(unseen_objects)}
    out = Path(cfg.out_dir)
    out.mkdir(parents=True, exist_ok=True)
    (out / "results.json").write_text(json.dumps(results, indent=2))
    (out / "README.md").write_text(report(results, cfg))
    print(f"affordance iou_unseen_yaws={results['mean_iou_unseen_yaws']:.1f} "
          f"iou_unseen_objects={results['mean_iou_unseen_objects']:.1f}")


def score(cfg) -> None:
    import numpy as np
    import torch

    from dexvip.affordance.dataset import load_dataset
    from dexvip.affordance.model import load_model
    from dexvip.affordance.training import mean, per_object_iou, predict

    torch.set_num_threads(int(cfg.train.threads))
    model, _ = load_model(cfg.train.checkpoint)
    arrays, meta = load_dataset(cfg.dataset.path)
    rows = np.arange(len(arrays["rgb"]))
    scores = per_object_iou(arrays, rows, predict(model, arrays["rgb"], arrays["depth"]))
    results = {"checkpoint": str(cfg.train.checkpoint), "dataset": str(cfg.dataset.path),
               "code_version": paths.code_version(), "frames": len(rows), "iou": scores, "mean_iou": mean(scores)}
    out = Path(cfg.out_dir)
    out.mkdir(parents=True, exist_ok=True)
    (out / "score.json").write_text(json.dumps(results, indent=2))
    lines = ["# Affordance model: IoU (%) on every frame of a dataset", "",
             f"`python -m dexvip.affordance score` of `{results['checkpoint']}` on `{results['dataset']}` "
             f"({len(rows)} frames; IoU pooled over each object's frames at probability 0.5). "
             f"Code version {results['code_version']}.", "", "| object | IoU |", "|---|---|",
             *(f"| {name} | {value:.1f} |" for name, value in sorted(scores.items())),
             f"| **mean** | {results['mean_iou']:.1f} |"]
    (out / "README.md").write_text("\n".join(lines) + "\n")
    print(f"affordance iou={results['mean_iou']:.1f}")


def report(results: dict, cfg) -> str:
    lines = ["# Affordance model: IoU (%) of the predicted masks", "",
             f"`python -m dexvip.affordance evaluate` on `{results['dataset']}`, checkpoint `{results['checkpoint']}`; "
             f"unseen yaws: yaw indices divisible by {cfg.train.held_out_yaw_every} (never trained on); unseen "
             f"objects: each object scored by the model of the {cfg.train.folds} object folds that did not train on it "
             f"(IoU pooled over the object's frames at probability 0.5). Code version {results['code_version']}.",
             "", "| object | unseen yaws | unseen object |", "|---|---|---|"]
    names = sorted(set(results["iou_unseen_yaws"]) | set(results["iou_unseen_objects"]))
    cell = lambda table, name: f"{table[name]:.1f}" if name in table else "n/a"  # noqa: E731
    for name in names:
        lines.append(f"| {name} | {cell(results['iou_unseen_yaws'], name)} | {cell(results['iou_unseen_objects'], name)} |")
    lines.append(f"| **mean** | {results['mean_iou_unseen_yaws']:.1f} | {results['mean_iou_unseen_objects']:.1f} |")
    return "\n".join(lines) + "\n"


def main() -> None:
    from dexvip.cli import run_hydra

    if len(sys.argv) < 2 or sys.argv[1] not in COMMANDS:
        raise SystemExit(f"usage: python -m dexvip.affordance {'|'.join(COMMANDS)} [overrides]")
    command = {"generate": generate, "train": train, "evaluate": evaluate, "score": score}[sys.argv.pop(1)]

    def run(cfg) -> None:
        check(cfg)
        command(cfg)

    run_hydra("affordance", run, {"affordance_schema": AffordanceRunConfig})


if __name__ == "__main__":
    main()
