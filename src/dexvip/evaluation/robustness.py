"""The robustness grid (Supp. E.2): the policy evaluated again at every object mass (kg) × scale (× the training
size) of ``robustness.masses`` × ``robustness.scales``, ``robustness.episodes_per_object`` episodes per object
per cell, each cell with its overall and per-object metrics.
"""

from __future__ import annotations

import dataclasses

from dexvip.evaluation.config import EvaluateConfig
from dexvip.evaluation.metrics import Protocol
from dexvip.evaluation.posture import PostureJudge
from dexvip.evaluation.protocol import EvaluationError, episode_schedule
from dexvip.evaluation.rollout import evaluate_episodes
from dexvip.evaluation.worlds import WorldSettings


def evaluate_robustness(
    settings: WorldSettings, policy, names, protocol: Protocol, posture: PostureJudge, ecfg: EvaluateConfig,
    workers: int,
) -> dict:
    """Every (mass, scale) cell of ``ecfg.robustness``: overall and per-object metrics."""
    rob = ecfg.robustness
    specs = episode_schedule(names, int(rob.episodes_per_object), list(ecfg.only_objects))
    cells = []
    for mass in rob.masses:
        for scale in rob.scales:
            if not (mass > 0 and scale > 0):
                raise EvaluationError(f"robustness: masses and scales must be > 0, got mass {mass} scale {scale}")
            cell = dataclasses.replace(settings, object_scale=float(scale), object_mass=float(mass))
            evaluation = evaluate_episodes(cell, policy, specs, protocol, posture, ecfg.worlds, workers, ecfg.seed)
            cells.append({"mass": float(mass), "scale": float(scale), "overall": evaluation.overall,
                          "per_object": evaluation.per_object, "seconds": evaluation.seconds})
    return {"masses": [float(m) for m in rob.masses], "scales": [float(s) for s in rob.scales],
            "episodes_per_object": int(rob.episodes_per_object), "cells": cells}

