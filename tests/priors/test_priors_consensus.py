import numpy as np
import pytest

from dexvip.priors.consensus import HAND_JOINT_INDEX, TooFewPoses, find_consensus, pose_dissimilarity


def _poses(rng, count, center, spread):
    poses = np.zeros((count, 30))
    poses[:, HAND_JOINT_INDEX] = center + rng.normal(0.0, spread, (count, len(HAND_JOINT_INDEX)))
    return poses


def test_medoid_is_an_inlier_with_30_percent_outliers():
    rng = np.random.default_rng(0)
    center = rng.uniform(0.0, 1.2, len(HAND_JOINT_INDEX))
    inliers = _poses(rng, 14, center, 0.05)
    outliers = np.zeros((6, 30))
    outliers[:, HAND_JOINT_INDEX] = rng.uniform(-0.5, 1.6, (6, len(HAND_JOINT_INDEX)))
    order = rng.permutation(20)
    poses = np.concatenate([inliers, outliers])[order]
    is_outlier = order >= 14
    result = find_consensus(poses, k=None, k_max=6, seed=0)
    assert not is_outlier[result.medoid]
    assert sum(result.cluster_sizes) == 20
    # Every inlier is in the consensus cluster; scattered outliers mostly are not (a random pose can
    # happen to lie nearer the inliers' medoid than any other).
    assert np.all(result.labels[~is_outlier] == 0)
    assert np.count_nonzero(result.labels[is_outlier] != 0) >= 4
    # The medoid is one of the most central inliers.
    inlier_rows = np.flatnonzero(~is_outlier)
    centrality = pose_dissimilarity(poses[inlier_rows]).sum(axis=1)
    assert result.medoid in inlier_rows[np.argsort(centrality)[:3]]


def test_two_modes_pick_the_larger_and_arm_joints_are_ignored():
    rng = np.random.default_rng(1)
    major = _poses(rng, 9, np.full(len(HAND_JOINT_INDEX), 1.0), 0.03)
    minor = _poses(rng, 5, np.full(len(HAND_JOINT_INDEX), 0.2), 0.03)
    poses = np.concatenate([minor, major])
    poses[:, :6] = rng.uniform(-1, 1, (14, 6))  # arm values differ wildly but must not matter
    result = find_consensus(poses, k=2, k_max=6, seed=0)
    assert result.k == 2 and result.cluster_sizes == (9, 5)
    assert result.medoid >= 5
    assert np.all(result.labels[:5] == 1)


def test_fewer_than_three_poses_are_refused():
    with pytest.raises(TooFewPoses, match=r"fewer than 3 poses \(2\)"):
        find_consensus(np.zeros((2, 30)), k=None, k_max=6, seed=0)
