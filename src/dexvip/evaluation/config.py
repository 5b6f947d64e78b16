"""The schema of ``conf/evaluate.yaml``: the evaluation's own settings (episodes, worlds, workers, outputs, video,
robustness grid), registered in Hydra's ConfigStore so the YAML can extend it; the run's config comes from its
checkpoint, and ``noise``/``eval`` left null take the checkpoint's own.
"""

from __future__ import annotations

import dataclasses
import enum
from dataclasses import field
from typing import Optional

from omegaconf import MISSING

from dexvip.config import EvalConfig, NoiseConfig, ObjectsConfig


class PolicyAction(enum.Enum):
    """What the evaluated actor does with its Gaussian: act its mean (the deterministic policy), or sample from
    it as during training (seeded per batch of episodes)."""

    mean = "mean"
    sample = "sample"


@dataclasses.dataclass
class VideoConfig:
    """Record the first ``episodes_per_object`` episodes of each object (0: none); frame size in pixels (even),
    playback frames/s, one frame every ``every`` control steps."""

    episodes_per_object: int = MISSING
    height: int = MISSING
    width: int = MISSING
    fps: int = MISSING
    every: int = MISSING


@dataclasses.dataclass
class RobustnessConfig:
    """Supp. E.2: evaluate at every object mass (kg) × scale (× the training size) of the grid."""

    enabled: bool = MISSING
    masses: list[float] = MISSING
    scales: list[float] = MISSING
    episodes_per_object: int = MISSING


@dataclasses.dataclass
class EvaluateConfig:
    """Schema of ``conf/evaluate.yaml``. ``noise``/``eval`` left null take the checkpoint's own."""

    checkpoint: Optional[str] = None
    sweep: Optional[str] = None
    action: PolicyAction = MISSING
    episodes_per_object: Optional[int] = None
    only_objects: list[str] = field(default_factory=list)
    objects: Optional[ObjectsConfig] = None
    out_dir: Optional[str] = None
    expected_obs: Optional[str] = None
    seed: int = MISSING
    worlds: int = MISSING
    workers: Optional[int] = None
    stability: bool = MISSING
    priors_file: Optional[str] = None
    noise: Optional[NoiseConfig] = None
    eval: Optional[EvalConfig] = None
    video: VideoConfig = field(default_factory=VideoConfig)
    robustness: RobustnessConfig = field(default_factory=RobustnessConfig)


SCHEMAS = {"evaluate_schema": EvaluateConfig}


def register_config() -> None:
    """Register the schema ``conf/evaluate.yaml`` extends."""
    from dexvip.cli import register_schemas

    register_schemas(SCHEMAS)
