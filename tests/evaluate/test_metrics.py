"""The grasp metrics on synthetic episode traces (paper protocol: 200 steps, window 50, six 50-step pushes)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from dexvip.evaluation.metrics import (
    DIRECTIONS,
    EpisodeTrace,
    Protocol,
    aggregate_summaries,
    hand_affordance_distance,
    is_stable,
    is_success,
    paired_difference,
    posture_score,
    score_episode,
    summarize,
)

PAPER = Protocol(episode_steps=200, success_window=50, perturbation_force=1.0, perturbation_steps=50,
                 functionality_threshold=0.03, posture_scale_deg=45.0)
T = PAPER.total_steps  # 500


def held_from(step: int, total: int = T) -> np.ndarray:
    """Grasped from ``step`` (0-based) to the end."""
    grasped = np.zeros(total, bool)
    grasped[step:] = True
    return grasped


def no_divergence(total: int = T) -> np.ndarray:
    return np.zeros(total, bool)


def trace(grasped: np.ndarray, distance: float = 0.01, error_deg: float | None = 0.0,
          diverged: np.ndarray | None = None) -> EpisodeTrace:
    """A trace whose hand points all lie ``distance`` m from their nearest affordance point."""
    dist = np.full((10, 20), 1.0)
    dist[:, 0] = distance
    return EpisodeTrace(
        object_name="mug", grasped=grasped, lifted=grasped.copy(),
        diverged=no_divergence(len(grasped)) if diverged is None else diverged,
        reward=np.ones(len(grasped)), hand_aff_dist=dist, joint_pos=np.zeros(30), posture_error_deg=error_deg,
    )


def test_success_needs_exactly_the_last_50_steps():
    assert is_success(held_from(150), no_divergence(), PAPER)  # steps 150..199: the whole window
    assert not is_success(held_from(151), no_divergence(), PAPER)  # 49 steps are not enough


def test_success_fails_on_a_gap_inside_the_window_and_ignores_one_before_it():
    gap_inside = held_from(0)
    gap_inside[150] = False
    assert not is_success(gap_inside, no_divergence(), PAPER)
    gap_before = held_from(0)
    gap_before[149] = False
    assert is_success(gap_before, no_divergence(), PAPER)


def test_success_ignores_the_perturbation_phase():
    grasped = held_from(150)
    grasped[200:] = False  # dropped during the pushes: still a success, not stable
    assert is_success(grasped, no_divergence(), PAPER)
    assert not is_stable(grasped, no_divergence(), PAPER)


def test_divergence_is_a_failure_even_if_grasped_flags_follow():
    diverged = no_divergence()
    diverged[100] = True  # the world restarts an episode after a blow-up; its flags do not count
    assert not is_success(held_from(0), diverged, PAPER)
    result = score_episode(trace(held_from(0), diverged=diverged), PAPER)
    assert result.diverged and not result.success and not result.stable
    assert result.reward == 100.0  # the steps before the blow-up


def test_stable_when_held_through_all_six_pushes():
    assert is_stable(held_from(150), no_divergence(), PAPER)


@pytest.mark.parametrize("direction", range(len(DIRECTIONS)))
def test_stability_fails_when_the_object_drops_in_any_one_direction(direction):
    grasped = held_from(150)
    grasped[200 + direction * 50 + 25] = False
    assert is_success(grasped, no_divergence(), PAPER)
    assert not is_stable(grasped, no_divergence(), PAPER)


def test_perturbation_schedule_pushes_each_direction_for_50_steps_after_the_episode():
    assert PAPER.force_at(199) is None and PAPER.force_at(500) is None
    assert np.array_equal(PAPER.force_at(200), [1.0, 0.0, 0.0])
    assert np.array_equal(PAPER.force_at(249), [1.0, 0.0, 0.0])
    assert np.array_equal(PAPER.force_at(250), [-1.0, 0.0, 0.0])
    assert np.array_equal(PAPER.force_at(499), [0.0, 0.0, -1.0])


def test_stability_is_nan_when_the_perturbation_phase_is_skipped():
    protocol = Protocol(200, 50, 1.0, 50, 0.03, 45.0, stability=False)
    assert protocol.total_steps == 200
    summary = summarize([score_episode(trace(held_from(150, 200)), protocol)])
    assert summary["success"] == 100.0 and math.isnan(summary["stability"])


def test_functionality_extremes():
    near = [score_episode(trace(held_from(0), distance=0.01), PAPER) for _ in range(3)]
    far = [score_episode(trace(held_from(0), distance=0.05), PAPER) for _ in range(3)]
    failed = score_episode(trace(np.zeros(T, bool), distance=0.01), PAPER)
    assert summarize(near + [failed])["functionality"] == 100.0  # failures do not count
    assert summarize(far)["functionality"] == 0.0
    assert math.isnan(summarize([failed])["functionality"])


def test_functionality_threshold_is_the_mean_nearest_distance():
    dist = np.full((10, 20), 1.0)
    dist[:5, 3] = 0.0
    dist[5:, 7] = 0.06
    assert hand_affordance_distance(dist) == pytest.approx(0.03)
    assert score_episode(trace(held_from(0), distance=0.029), PAPER).functional
    assert not score_episode(trace(held_from(0), distance=0.031), PAPER).functional


def test_posture_extremes():
    assert posture_score(0.0, 45.0) == 100.0
    assert posture_score(45.0, 45.0) == 0.0
    assert posture_score(90.0, 45.0) == 0.0
    assert posture_score(22.5, 45.0) == 50.0
    perfect = score_episode(trace(held_from(0), error_deg=0.0), PAPER)
    off = score_episode(trace(held_from(0), error_deg=60.0), PAPER)
    assert summarize([perfect])["posture"] == 100.0
    assert summarize([off])["posture"] == 0.0


def test_posture_is_over_successful_grasps_and_nan_without_priors():
    good = score_episode(trace(held_from(0), error_deg=0.0), PAPER)
    failed_far_off = score_episode(trace(np.zeros(T, bool), error_deg=90.0), PAPER)
    assert summarize([good, failed_far_off])["posture"] == 100.0
    assert math.isnan(summarize([score_episode(trace(held_from(0), error_deg=None), PAPER)])["posture"])


def test_summary_rates():
    results = [score_episode(trace(held_from(150)), PAPER), score_episode(trace(np.zeros(T, bool)), PAPER)]
    summary = summarize(results)
    assert summary["success"] == 50.0 and summary["stability"] == 50.0 and summary["lift_rate"] == 50.0
    assert summary["episodes"] == 2 and summary["successes"] == 1
    assert summary["episode_reward"] == 200.0


def test_protocol_rejects_a_window_longer_than_the_episode():
    with pytest.raises(ValueError, match="success_window"):
        Protocol(50, 60, 1.0, 5, 0.03, 45.0)


def test_aggregate_over_seeds():
    stats = aggregate_summaries([{"success": 40.0}, {"success": 60.0}, {"success": float("nan")}], keys=("success",))
    assert stats["success"] == {"mean": 50.0, "std": pytest.approx(math.sqrt(200.0)), "runs": 2}


def test_paired_difference_of_a_method_that_always_wins():
    result = paired_difference([100.0] * 20, [0.0] * 20, confidence=0.95, resamples=200, seed=0)
    assert result["difference"] == 100.0 and result["ci_low"] == 100.0 and result["ci_high"] == 100.0
    assert result["probability_of_improvement"] == 1.0 and result["pairs"] == 20
    tie = paired_difference([100.0, 0.0], [100.0, 0.0], confidence=0.95, resamples=200, seed=0)
    assert tie["probability_of_improvement"] == 0.5
