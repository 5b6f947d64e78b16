"""Training and scoring the affordance network on a dataset of ``dexvip.affordance.dataset``.

Splits are by object and by yaw: the samples whose ``yaw_index`` is a multiple of ``held_out_yaw_every`` are
never trained on (the "unseen yaws" of training objects), and ``folds`` object folds (object ``i`` of the
dataset in fold ``i % folds``) give each object a score from a model that never saw it. IoU is pooled over
an object's samples (summed intersection over summed union of the masks at probability 0.5); the mean IoU is
the mean over objects.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch
from torch import nn

from dexvip.affordance.model import AffordanceUNet


@dataclass(frozen=True)
class TrainSettings:
    """epochs over the training samples, minibatch size, Adam's learning rate; the positive class's loss
    weight is the training masks' negative-to-positive pixel ratio, capped at ``max_pos_weight``."""

    epochs: int
    batch_size: int
    lr: float
    max_pos_weight: float


def training_indices(arrays: dict, held_out_yaw_every: int, excluded_objects=()) -> np.ndarray:
    """Samples to train on: not at a held-out yaw, not of an excluded object (indices into ``object_names``)."""
    keep = arrays["yaw_index"] % held_out_yaw_every != 0
    keep &= ~np.isin(arrays["object_index"], list(excluded_objects))
    return np.flatnonzero(keep)


def unseen_yaw_indices(arrays: dict, held_out_yaw_every: int) -> np.ndarray:
    return np.flatnonzero(arrays["yaw_index"] % held_out_yaw_every == 0)


def object_folds(arrays: dict, folds: int) -> list[list[int]]:
    """Object indices of each fold: object ``i`` in fold ``i % folds``."""
    n = len(arrays["object_names"])
    return [[i for i in range(n) if i % folds == f] for f in range(folds)]


def train_model(arrays: dict, indices: np.ndarray, channels, max_depth: float, settings: TrainSettings,
                seed: int, log=None) -> tuple[AffordanceUNet, list[float]]:
    """A network trained on the samples ``indices`` of ``arrays``, and its mean loss per epoch."""
    torch.manual_seed(seed)
    generator = torch.Generator().manual_seed(seed)
    model = AffordanceUNet(channels, max_depth)
    rgb = torch.from_numpy(arrays["rgb"][indices])
    depth = torch.from_numpy(arrays["depth"][indices])
    mask = torch.from_numpy(arrays["mask"][indices]).float()
    positive = float(mask.mean())
    pos_weight = min(settings.max_pos_weight, (1.0 - positive) / max(positive, 1e-6))
    loss_fn = nn.BCEWithLogitsLoss(pos_weight=torch.tensor(pos_weight))
    optimizer = torch.optim.Adam(model.parameters(), lr=settings.lr)
    losses = []
    model.train()
    for epoch in range(settings.epochs):
        order = torch.randperm(len(indices), generator=generator)
        total = 0.0
        for start in range(0, len(order), settings.batch_size):
            batch = order[start : start + settings.batch_size]
            loss = loss_fn(model(rgb[batch], depth[batch]), mask[batch])
            optimizer.zero_grad()
            loss.backward()
            optimizer.step()
            total += loss.item() * len(batch)
        losses.append(total / len(order))
        if log is not None:
            log(f"epoch {epoch + 1}/{settings.epochs}: loss {losses[-1]:.4f}")
    return model.eval(), losses


@torch.no_grad()
def predict(model: AffordanceUNet, rgb: np.ndarray, depth: np.ndarray, batch_size: int = 64) -> np.ndarray:
    """Predicted masks (N, 1, H, W) bool (probability > 0.5) of frames (N, 3, H, W) uint8 and (N, 1, H, W) m."""
    model.eval()
    out = [model(torch.from_numpy(rgb[i : i + batch_size]), torch.from_numpy(depth[i : i + batch_size])) > 0.0
           for i in range(0, len(rgb), batch_size)]
    return torch.cat(out).numpy()


def per_object_iou(arrays: dict, indices: np.ndarray, predicted: np.ndarray) -> dict[str, float]:
    """Pooled IoU (%) per object name over the samples ``indices`` (``predicted`` aligned with them); an object
    whose masks and predictions are all empty is left out."""
    truth = arrays["mask"][indices].astype(bool)
    objects = arrays["object_index"][indices]
    scores = {}
    for index in np.unique(objects):
        rows = objects == index
        union = np.logical_or(truth[rows], predicted[rows]).sum()
        if union:
            scores[str(arrays["object_names"][index])] = 100.0 * np.logical_and(truth[rows], predicted[rows]).sum() / union
    return scores


def mean(scores: dict[str, float]) -> float:
    return float(np.mean(list(scores.values()))) if scores else float("nan")
