"""Grasp success, the one rule that training's success rate, the success-driven curricula (noise ramp, object
sampling) and the evaluation's Success metric all count: an episode succeeds when it ends with at least
``window`` consecutive control steps of the object grasped (``StepQuantities.grasped``: hand–object contact,
no object–table contact). A step from a divergence (physics blow-up) on is never grasped, so a diverged
episode fails."""

from __future__ import annotations

import numpy as np


def succeeded(final_grasped_run, window: int):
    """Whether an episode that ended with ``final_grasped_run`` consecutive grasped steps succeeded; an int, or
    an array or tensor of them (elementwise)."""
    return final_grasped_run >= window


def valid_grasp(grasped: np.ndarray, diverged: np.ndarray) -> np.ndarray:
    """``grasped`` (T,) with every step from the first divergence on set to False."""
    return np.asarray(grasped, bool) & ~np.logical_or.accumulate(np.asarray(diverged, bool))


def final_grasped_run(grasped: np.ndarray, diverged: np.ndarray) -> int:
    """How many of the last steps of an episode's (T,) flags are grasped without a break (``valid_grasp``)."""
    breaks = np.flatnonzero(~valid_grasp(grasped, diverged))
    return len(grasped) - int(breaks[-1]) - 1 if len(breaks) else len(grasped)


def grasp_success(grasped: np.ndarray, diverged: np.ndarray, window: int) -> bool:
    """Whether the episode of these (T,) per-step flags succeeded."""
    return bool(succeeded(final_grasped_run(grasped, diverged), window))
