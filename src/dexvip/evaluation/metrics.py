"""The paper's grasp metrics (Sec. 4 "Metrics", Supp. E.2) from per-episode traces, and their aggregation.

Every metric is on a 0–100 scale, higher is better. Step ``t`` of a trace is the state after the ``t``-th
action (0-based), so the grasp phase is steps ``0 .. episode_steps - 1`` and the perturbation phase follows it.

- **Success**: the object is grasped (hand–object contact, no object–table contact: the task's ``grasped``
  flag) at every one of the last ``success_window`` steps of the grasp phase (steps 150–199 of 200 with the
  paper's 50), and the physics did not diverge during the grasp phase (``dexvip.sim.grasp_success``).
- **Stability**: after the grasp phase, a force of ``perturbation_force`` N pushes the object's centre of mass
  along +x, -x, +y, -y, +z, -z (world frame) in turn, ``perturbation_steps`` steps each, while the policy keeps
  acting. A grasp is stable if it is a success and the object stays grasped at every perturbation step without
  divergence. Share of all episodes (so Stability <= Success).
- **Functionality**: among successful grasps, the share whose mean over the 10 hand points of the distance to
  the nearest of the 20 ground-truth affordance points, at the last grasp step, is at most
  ``functionality_threshold`` m. NaN without successes.
- **Posture**: among successful grasps (with a hand-pose prior for the object), the mean of
  ``100 * max(0, 1 - err / posture_scale_deg)``, with ``err`` the hand's R_pose-weighted mean absolute joint
  error (degrees) against the object's target pose at the last grasp step (``PoseReward.error``): 100 at the
  target pose, 0 at ``posture_scale_deg`` or more. NaN without successes or priors.

Also: lift rate (share of episodes lifted — grasped, no hand–table contact — at the last grasp step, 0–100),
the mean episode reward (sum over the grasp phase, the reward as defined, before any scaling for the critic)
and the number of diverged episodes. A diverged episode (physics blow-up) is a failure for every metric and
counts as an episode; steps from a divergence on are not grasped and earn no reward.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

import numpy as np
import torch

from dexvip.sim.grasp_success import grasp_success, valid_grasp

METRICS = ("success", "stability", "functionality", "posture")
SUMMARY_KEYS = (*METRICS, "lift_rate", "episode_reward")
# The perturbation directions, world frame, in the order they are applied.
DIRECTIONS = np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]], dtype=np.float64)
DIRECTION_NAMES = ("+x", "-x", "+y", "-y", "+z", "-z")


@dataclasses.dataclass(frozen=True)
class Protocol:
    """Constants of the evaluation protocol (``conf/eval``) and the episode length (control steps)."""

    episode_steps: int
    success_window: int
    perturbation_force: float  # N
    perturbation_steps: int  # control steps per direction
    functionality_threshold: float  # m
    posture_scale_deg: float
    stability: bool = True  # run the perturbation phase

    def __post_init__(self):
        if not 0 < self.success_window <= self.episode_steps:
            raise ValueError(
                f"eval.success_window={self.success_window} must be in [1, episode_steps={self.episode_steps}]"
            )
        if self.stability and self.perturbation_steps < 1:
            raise ValueError(f"eval.perturbation_steps={self.perturbation_steps} must be >= 1")
        if not self.posture_scale_deg > 0:
            raise ValueError(f"eval.posture_scale_deg={self.posture_scale_deg} must be > 0")

    @classmethod
    def from_config(cls, eval_cfg: Any, episode_steps: int, stability: bool = True) -> Protocol:
        return cls(
            episode_steps=int(episode_steps),
            success_window=int(eval_cfg.success_window),
            perturbation_force=float(eval_cfg.perturbation_force),
            perturbation_steps=int(eval_cfg.perturbation_steps),
            functionality_threshold=float(eval_cfg.functionality_threshold),
            posture_scale_deg=float(eval_cfg.posture_scale_deg),
            stability=bool(stability),
        )

    @property
    def perturbation_total(self) -> int:
        return len(DIRECTIONS) * self.perturbation_steps if self.stability else 0

    @property
    def total_steps(self) -> int:
        """Control steps of an evaluation episode: the grasp phase, then the perturbation phase."""
        return self.episode_steps + self.perturbation_total

    def force_at(self, step: int) -> np.ndarray | None:
        """The force (N, world frame) on the object during step ``step``; ``None`` in the grasp phase."""
        k = step - self.episode_steps
        if k < 0 or k >= self.perturbation_total:
            return None
        return self.perturbation_force * DIRECTIONS[k // self.perturbation_steps]


@dataclasses.dataclass(frozen=True)
class EpisodeTrace:
    """What one evaluation episode yields: per-step flags and reward over ``Protocol.total_steps`` steps, and the
    hand's state at the last grasp step (ground truth, not the noisy observation)."""

    object_name: str
    grasped: np.ndarray  # (T,) bool
    lifted: np.ndarray  # (T,) bool
    diverged: np.ndarray  # (T,) bool, True at the step the physics blew up
    reward: np.ndarray  # (T,) float
    hand_aff_dist: np.ndarray  # (10, 20) m, last grasp step
    joint_pos: np.ndarray  # (30,) rad / m, last grasp step
    posture_error_deg: float | None  # R_pose-weighted mean |joint error| (deg); None without a prior


@dataclasses.dataclass(frozen=True)
class EpisodeResult:
    """The metrics of one episode (booleans, or ``None`` where a metric does not apply)."""

    object_name: str
    success: bool
    stable: bool | None  # None when the perturbation phase was not run
    functional: bool | None  # None unless successful
    posture: float | None  # 0–100; None unless successful with a prior
    hand_affordance_distance: float  # m
    posture_error_deg: float | None
    lifted: bool
    reward: float
    diverged: bool
    grasped_steps: int  # grasp-phase steps with the object grasped


def is_success(grasped: np.ndarray, diverged: np.ndarray, protocol: Protocol) -> bool:
    """Grasped at each of the last ``success_window`` grasp-phase steps, no divergence in the grasp phase."""
    end = protocol.episode_steps
    if len(grasped) < end:
        return False
    return grasp_success(grasped[:end], diverged[:end], protocol.success_window)


def is_stable(grasped: np.ndarray, diverged: np.ndarray, protocol: Protocol) -> bool | None:
    """A success that stays grasped at every perturbation step; ``None`` if the protocol skips perturbations."""
    if not protocol.stability:
        return None
    end = protocol.total_steps
    if len(grasped) < end or not is_success(grasped, diverged, protocol):
        return False
    held = valid_grasp(grasped[:end], diverged[:end])
    return bool(held[protocol.episode_steps : end].all())


def hand_affordance_distance(hand_aff_dist: np.ndarray) -> float:
    """Mean over the hand points of the distance (m) to the nearest affordance point; ``hand_aff_dist`` (10, 20)."""
    return float(np.asarray(hand_aff_dist, float).min(axis=1).mean())


def posture_score(error_deg: float, scale_deg: float) -> float:
    """``100 * max(0, 1 - error_deg / scale_deg)``: 100 at the target pose, 0 at ``scale_deg`` or more."""
    return 100.0 * max(0.0, 1.0 - float(error_deg) / scale_deg)


def score_episode(trace: EpisodeTrace, protocol: Protocol) -> EpisodeResult:
    success = is_success(trace.grasped, trace.diverged, protocol)
    distance = hand_affordance_distance(trace.hand_aff_dist)
    has_prior = trace.posture_error_deg is not None
    end = protocol.episode_steps
    after_divergence = np.logical_or.accumulate(np.asarray(trace.diverged[:end], bool))
    return EpisodeResult(
        object_name=trace.object_name,
        success=success,
        stable=is_stable(trace.grasped, trace.diverged, protocol),
        functional=(distance <= protocol.functionality_threshold) if success else None,
        posture=posture_score(trace.posture_error_deg, protocol.posture_scale_deg) if success and has_prior else None,
        hand_affordance_distance=distance,
        posture_error_deg=trace.posture_error_deg,
        lifted=bool(valid_grasp(trace.lifted[:end], trace.diverged[:end])[end - 1]),
        reward=float(np.sum(np.where(after_divergence, 0.0, trace.reward[:end]))),
        diverged=bool(np.any(trace.diverged)),
        grasped_steps=int(valid_grasp(trace.grasped[:end], trace.diverged[:end]).sum()),
    )


def _percent(flags: Sequence[bool]) -> float:
    return 100.0 * float(np.mean(flags)) if len(flags) else math.nan


def summarize(results: Sequence[EpisodeResult]) -> dict[str, float | int]:
    """The metrics of a set of episodes (see the module docstring); NaN where undefined."""
    successes = [r for r in results if r.success]
    stable = [r.stable for r in results if r.stable is not None]
    postures = [r.posture for r in successes if r.posture is not None]
    return {
        "success": _percent([r.success for r in results]),
        "stability": _percent(stable) if len(stable) == len(results) else math.nan,
        "functionality": _percent([r.functional for r in successes]),
        "posture": float(np.mean(postures)) if postures else math.nan,
        "lift_rate": _percent([r.lifted for r in results]),
        "episode_reward": float(np.mean([r.reward for r in results])) if results else math.nan,
        "episodes": len(results),
        "successes": len(successes),
        "diverged": sum(r.diverged for r in results),
    }


def summarize_by_object(results: Sequence[EpisodeResult]) -> dict[str, dict[str, float | int]]:
    names = list(dict.fromkeys(r.object_name for r in results))
    return {name: summarize([r for r in results if r.object_name == name]) for name in names}


# ----- across runs ---------------------------------------------------------------------------------------
def mean_std(values: Iterable[float]) -> tuple[float, float, int]:
    """Mean, sample standard deviation (0 for one value) and count of the finite ``values``."""
    finite = [float(v) for v in values if v is not None and math.isfinite(float(v))]
    if not finite:
        return math.nan, math.nan, 0
    return float(np.mean(finite)), float(np.std(finite, ddof=1)) if len(finite) > 1 else 0.0, len(finite)


def aggregate_summaries(summaries: Sequence[Mapping[str, Any]], keys: Sequence[str] = SUMMARY_KEYS) -> dict:
    """Per key, mean ± std over runs (seeds) of their summaries: ``{key: {"mean", "std", "runs"}}``."""
    out = {}
    for key in keys:
        mean, std, n = mean_std(s.get(key) for s in summaries)
        out[key] = {"mean": mean, "std": std, "runs": n}
    return out


def paired_difference(
    first: Sequence[float], second: Sequence[float], confidence: float, resamples: int, seed: int
) -> dict[str, float | int]:
    """Mean paired difference ``first - second`` with a bootstrap interval and the probability that ``first``
    beats ``second`` on a pair (ties count half), by TorchRL's ``paired_comparison``."""
    from torchrl.collectors import paired_comparison

    if len(first) != len(second):
        raise ValueError(f"paired samples differ in length: {len(first)} and {len(second)}")
    if not first:
        return {"difference": math.nan, "ci_low": math.nan, "ci_high": math.nan,
                "probability_of_improvement": math.nan, "pairs": 0}
    result = paired_comparison(
        torch.tensor(first, dtype=torch.float64), torch.tensor(second, dtype=torch.float64), statistic="mean",
        confidence=confidence, num_resamples=resamples, generator=torch.Generator().manual_seed(seed),
    )
    return {
        "difference": float(result["estimate"]),
        "ci_low": float(result["ci_low"]),
        "ci_high": float(result["ci_high"]),
        "probability_of_improvement": float(result["probability_of_improvement"]),
        "pairs": len(first),
    }
