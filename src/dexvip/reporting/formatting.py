"""How the report writes numbers, seeds and frame counts, and the metrics' titles."""

from __future__ import annotations

import math
from collections.abc import Sequence

from dexvip.evaluation.metrics import mean_std

METRIC_TITLES = {"success": "Success", "stability": "Stability", "functionality": "Functionality", "posture": "Posture"}


def fmt(value: float | None, digits: int = 1) -> str:
    return "–" if value is None or not math.isfinite(value) else f"{value:.{digits}f}"


def mean_std_text(values: Sequence[float | None]) -> str:
    mean, std, n = mean_std(values)
    return "–" if n == 0 else f"{mean:.1f} ± {std:.1f}"


def seeds_text(count: int) -> str:
    return f"{count} seed{'' if count == 1 else 's'}"


def frames_text(frames: int) -> str:
    return f"{frames / 1e6:g}M" if frames >= 1_000_000 else f"{frames / 1e3:g}k"
