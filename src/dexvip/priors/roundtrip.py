"""Round trip of the retargeting: random Adroit poses → their 21 keypoints → retarget → joint-angle error.

The Adroit keypoints come from forward kinematics of the full 30-joint configuration, expressed in the
forearm's rest frame (the frame in which the retargeting reads the arm rotations). Errors (degrees):

- per finger joint, over the 22 finger joints (:data:`FINGER_JOINTS`), grouped per finger;
- palm orientation: the angle between the true palm orientation (arm rotations and wrist together) and the
  retargeted one (arm rotations, wrist 0), since the arm/wrist split is not observable from a hand alone.

Arm slides are not recoverable and not scored; the wrist joints are not scored as joints (always 0).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from dexvip.priors.kinematics import FINGER_JOINT_GROUPS, FINGER_JOINTS, AdroitHand
from dexvip.sim.adroit_model import JOINTS


@dataclasses.dataclass(frozen=True)
class RoundTripResult:
    """Absolute errors in degrees: ``joint_errors`` (N, 22) over FINGER_JOINTS, ``palm_errors`` (N,)."""

    joint_errors: np.ndarray
    palm_errors: np.ndarray

    @property
    def mean(self) -> float:
        return float(self.joint_errors.mean())

    def per_finger(self) -> dict[str, float]:
        return {finger: float(self.joint_errors[:, [FINGER_JOINTS.index(j) for j in joints]].mean())
                for finger, joints in FINGER_JOINT_GROUPS.items()}

    def per_joint(self) -> dict[str, float]:
        return dict(zip(FINGER_JOINTS, self.joint_errors.mean(axis=0).tolist()))


def random_configurations(hand: AdroitHand, count: int, seed: int) -> np.ndarray:
    """``count`` joint vectors (count, 30) uniform within the joint ranges (arm slides 0)."""
    rng = np.random.default_rng(seed)
    joints = rng.uniform(hand.joint_range[:, 0], hand.joint_range[:, 1], size=(count, len(JOINTS)))
    joints[:, [JOINTS.index(name) for name in ("ARTx", "ARTy", "ARTz")]] = 0.0
    return joints


def round_trip(hand: AdroitHand, retarget, configurations: np.ndarray, keypoint_noise_m: float = 0.0,
               seed: int = 0) -> RoundTripResult:
    """Retarget the keypoints of each configuration with ``retarget`` ((21, 3) → (30,)) and score it.

    ``keypoint_noise_m``: standard deviation of Gaussian noise added to every keypoint coordinate (metres).
    """
    rng = np.random.default_rng(seed)
    joint_errors, palm_errors = [], []
    for truth in configurations:
        keypoints = hand.forearm_rest_frame(hand.keypoints_world(truth))
        keypoints = keypoints + rng.normal(0.0, keypoint_noise_m, keypoints.shape) if keypoint_noise_m else keypoints
        estimate = retarget(keypoints)
        joint_errors.append(np.abs(estimate[hand.finger_index] - truth[hand.finger_index]))
        true_palm = hand.palm_rotation_world(truth)
        estimated_palm = hand.palm_rotation_world(estimate)
        cosine = (np.trace(true_palm.T @ estimated_palm) - 1.0) / 2.0
        palm_errors.append(np.arccos(np.clip(cosine, -1.0, 1.0)))
    return RoundTripResult(np.degrees(np.array(joint_errors)), np.degrees(np.array(palm_errors)))
