"""The trained affordance network as the world's affordance predictor (``obs.affordance=predicted``)."""

from __future__ import annotations

import functools

import numpy as np
import torch

from dexvip.affordance.model import AffordanceUNet, load_model

# When no pixel reaches probability 0.5, the mask is this many most probable pixels (the paper's M = 20
# points are then sampled from them): the episode always has affordance points to track.
FALLBACK_PIXELS = 20


class MaskPredictor:
    """``(rgb (3, H, W) uint8, depth (1, H, W) m) -> (H, W) bool``: the pixels the network gives probability
    above 0.5, or its ``FALLBACK_PIXELS`` most probable pixels if there are none."""

    def __init__(self, model: AffordanceUNet):
        self.model = model.eval()

    @torch.no_grad()
    def __call__(self, rgb: np.ndarray, depth: np.ndarray) -> np.ndarray:
        logits = self.model(torch.from_numpy(np.ascontiguousarray(rgb))[None],
                            torch.from_numpy(np.ascontiguousarray(depth))[None])[0, 0].numpy()
        mask = logits > 0.0
        if not mask.any():
            top = np.argpartition(logits.ravel(), -FALLBACK_PIXELS)[-FALLBACK_PIXELS:]
            mask.ravel()[top] = True
        return mask


@functools.lru_cache(maxsize=2)
def predictor_from_file(path: str) -> MaskPredictor:
    """One predictor per model file and process, shared by the process's worlds."""
    return MaskPredictor(load_model(path)[0])
