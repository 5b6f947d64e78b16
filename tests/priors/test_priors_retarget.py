"""Round trip of both retargeting methods (bounds set from bench/retarget_roundtrip.py, 200 poses, seed 0:
analytic 1.36 deg mean (little finger 5.96, the LFJ4 rule; other fingers < 1e-10), optimisation < 1e-5 deg;
with 2 mm keypoint noise 6.9 and 5.2 deg)."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from dexvip.priors.bank import GRASP_TEMPLATES, hand_keypoints
from dexvip.priors.retarget import AnalyticRetargeter, OptimisationRetargeter, make_retargeter
from dexvip.priors.roundtrip import random_configurations, round_trip
from dexvip.sim.adroit_model import JOINTS

RATIO = 0.25


@pytest.fixture(scope="module")
def configurations(adroit_hand):
    return random_configurations(adroit_hand, 40, seed=3)


def test_analytic_round_trip_is_exact_except_the_little_metacarpal_rule(adroit_hand, configurations):
    result = round_trip(adroit_hand, AnalyticRetargeter(adroit_hand, RATIO).retarget, configurations)
    per_finger = result.per_finger()
    assert result.mean < 2.5
    for finger in ("index", "middle", "ring", "thumb"):
        assert per_finger[finger] < 0.01
    # LFJ4 is not in a human hand: the paper's 0.25 x knuckle elevation differs from the random truth.
    assert 1.0 < per_finger["little"] < 10.0
    assert np.median(result.palm_errors) < 0.01


def test_optimisation_round_trip_meets_the_target(adroit_hand, configurations):
    retargeter = make_retargeter("optimisation", adroit_hand, RATIO)
    result = round_trip(adroit_hand, retargeter.retarget, configurations)
    assert result.mean <= 3.0                      # the target
    assert max(result.per_finger().values()) < 0.05  # measured: < 1e-5
    # Started far away (mid-range pose) instead of from the analytic solution, it still converges.
    middle = adroit_hand.joint_range.mean(axis=1)
    cold = round_trip(adroit_hand, lambda k: retargeter.retarget(k, middle), configurations[:15])
    assert cold.mean < 0.5


def test_optimisation_beats_analytic_under_keypoint_noise(adroit_hand, configurations):
    analytic = AnalyticRetargeter(adroit_hand, RATIO)
    optimisation = OptimisationRetargeter(adroit_hand, analytic)
    noisy_a = round_trip(adroit_hand, analytic.retarget, configurations[:20], keypoint_noise_m=0.002, seed=5)
    noisy_o = round_trip(adroit_hand, optimisation.retarget, configurations[:20], keypoint_noise_m=0.002, seed=5)
    assert noisy_o.mean < noisy_a.mean < 10.0
    assert noisy_o.mean < 7.0


def test_retargeting_does_not_depend_on_the_camera(adroit_hand, human_hand):
    keypoints = hand_keypoints(human_hand, GRASP_TEMPLATES["pinch"])
    rotated = keypoints @ Rotation.from_euler("xyz", [0.4, -1.2, 2.0]).as_matrix().T + 0.5
    for method in ("analytic", "optimisation"):
        retargeter = make_retargeter(method, adroit_hand, RATIO)
        a, b = retargeter.retarget(keypoints), retargeter.retarget(rotated)
        np.testing.assert_allclose(a[adroit_hand.finger_index], b[adroit_hand.finger_index], atol=1e-6)
        assert np.all(a[adroit_hand.wrist_index] == 0.0) and np.all(a[:3] == 0.0)  # wrist, arm slides
        low, high = adroit_hand.joint_range.T
        assert np.all((a >= low - 1e-12) & (a <= high + 1e-12))


def test_warm_started_sequence_tracks_a_moving_hand(adroit_hand):
    retargeter = make_retargeter("optimisation", adroit_hand, RATIO)
    start, end = random_configurations(adroit_hand, 2, seed=11)
    path = np.linspace(start, end, 6)
    keypoints = [adroit_hand.forearm_rest_frame(adroit_hand.keypoints_world(q)) for q in path]
    solved = retargeter.retarget_sequence(np.array(keypoints))
    assert solved.shape == (6, len(JOINTS))
    errors = np.abs(solved[:, adroit_hand.finger_index] - path[:, adroit_hand.finger_index])
    assert np.degrees(errors).max() < 0.05
