"""The affordance network: a small U-Net (Ronneberger et al., 2015) from an egocentric RGB-D frame to the
logits of its binary affordance mask.

Written from torch.nn layers: the maintained segmentation libraries (segmentation-models-pytorch,
torchvision's models) need torchvision, whose only builds for the pinned CPU torch are not on the package
registries this project installs from, and a 64x64 input needs no pretrained encoder.
"""

from __future__ import annotations

from collections.abc import Sequence

import torch
from torch import nn


def _double_conv(inputs: int, outputs: int) -> nn.Sequential:
    return nn.Sequential(
        nn.Conv2d(inputs, outputs, 3, padding=1), nn.BatchNorm2d(outputs), nn.ReLU(inplace=True),
        nn.Conv2d(outputs, outputs, 3, padding=1), nn.BatchNorm2d(outputs), nn.ReLU(inplace=True),
    )


class AffordanceUNet(nn.Module):
    """(rgb (B, 3, H, W) uint8, depth (B, 1, H, W) m) -> mask logits (B, 1, H, W).

    ``channels`` are the widths of the encoder's levels (each after the first halves the resolution: H and W
    must be divisible by ``2 ** (len(channels) - 1)``); depth enters clipped to ``max_depth`` metres and
    divided by it, RGB divided by 255.
    """

    def __init__(self, channels: Sequence[int], max_depth: float):
        super().__init__()
        channels = [int(c) for c in channels]
        self.channels = channels
        self.max_depth = float(max_depth)
        self.down = nn.ModuleList(_double_conv(i, o) for i, o in zip([4, *channels[:-1]], channels))
        self.pool = nn.MaxPool2d(2)
        self.up = nn.ModuleList(nn.ConvTranspose2d(o, i, 2, stride=2) for i, o in zip(channels[:-1], channels[1:]))
        self.merge = nn.ModuleList(_double_conv(2 * c, c) for c in channels[:-1])
        self.head = nn.Conv2d(channels[0], 1, 1)

    def forward(self, rgb: torch.Tensor, depth: torch.Tensor) -> torch.Tensor:
        x = torch.cat([rgb.float() / 255.0, depth.float().clamp(0.0, self.max_depth) / self.max_depth], dim=1)
        skips = []
        for level, block in enumerate(self.down):
            x = block(x if level == 0 else self.pool(x))
            skips.append(x)
        for level in reversed(range(len(self.up))):
            x = self.merge[level](torch.cat([self.up[level](x), skips[level]], dim=1))
        return self.head(x)

    def config(self) -> dict:
        return {"channels": self.channels, "max_depth": self.max_depth}


def save_model(model: AffordanceUNet, path, metadata: dict) -> None:
    """The weights, the constructor's arguments and ``metadata`` (how it was trained) in one file."""
    from pathlib import Path

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    partial = path.with_name(path.name + ".partial")
    torch.save({"state_dict": model.state_dict(), "config": model.config(), "metadata": metadata}, partial)
    partial.replace(path)


def load_model(path) -> tuple[AffordanceUNet, dict]:
    """A saved model in eval mode and its metadata; a one-line error for a missing or unreadable file."""
    from pathlib import Path

    from dexvip.errors import UserError

    path = Path(path)
    if not path.is_file():
        raise UserError(f"affordance model not found: {path} (python -m dexvip.affordance train)")
    try:
        saved = torch.load(path, map_location="cpu", weights_only=True)
        model = AffordanceUNet(**saved["config"])
        model.load_state_dict(saved["state_dict"])
    except Exception as error:  # torch raises many types for a torn or foreign file (an UnpicklingError among them)
        raise UserError(f"affordance model {path} cannot be read ({type(error).__name__}): torn or not a dexvip "
                        "affordance model (python -m dexvip.affordance train writes one)") from None
    return model.eval(), saved.get("metadata", {})
