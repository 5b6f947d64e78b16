"""The consensus pose of an object: k-medoids (FasterPAM, library ``kmedoids``) over its retargeted poses.

Dissimilarity between two robot poses: the mean absolute joint-angle difference (radians) over the 24 hand
joints, the quantity R_pose penalises (the arm is left out, as in the paper). The number of clusters is either
given or chosen by the mean silhouette over k = 2 … k_max (k_max is capped at n - 1). The target pose is the
medoid of the largest cluster (ties: the cluster with the smaller total dissimilarity to its medoid); every
pose outside that cluster counts as an outlier.
"""

from __future__ import annotations

import dataclasses

import kmedoids
import numpy as np

from dexvip.errors import UserError
from dexvip.sim.adroit_model import HAND_JOINTS, JOINTS

MIN_POSES = 3
HAND_JOINT_INDEX = np.array([JOINTS.index(name) for name in HAND_JOINTS])


class TooFewPoses(UserError):
    """Fewer poses than clustering needs."""


@dataclasses.dataclass(frozen=True)
class Consensus:
    """Clustering of one object's poses; clusters are numbered by size, 0 the largest."""

    medoid: int
    labels: np.ndarray
    cluster_sizes: tuple[int, ...]
    k: int
    silhouette: float

    @property
    def outliers(self) -> np.ndarray:
        """Indices of the poses outside the largest cluster."""
        return np.flatnonzero(self.labels != 0)


def pose_dissimilarity(joint_angles: np.ndarray) -> np.ndarray:
    """(n, n) mean absolute difference over the hand joints of (n, 30) poses, radians."""
    hand = np.asarray(joint_angles, dtype=np.float64)[:, HAND_JOINT_INDEX]
    return np.abs(hand[:, None, :] - hand[None, :, :]).mean(axis=-1)


def find_consensus(joint_angles: np.ndarray, k: int | None, k_max: int, seed: int) -> Consensus:
    """Cluster (n, 30) poses; ``k`` None chooses it by silhouette in [2, min(k_max, n - 1)]."""
    count = len(joint_angles)
    if count < MIN_POSES:
        raise TooFewPoses(f"fewer than {MIN_POSES} poses ({count})")
    diss = pose_dissimilarity(joint_angles)
    if k is not None:
        if not 1 <= k <= count:
            raise ValueError(f"k must be between 1 and the number of poses ({count}), got {k}")
        candidates = [k]
    else:
        candidates = list(range(2, max(2, min(k_max, count - 1)) + 1))
    best = None
    for clusters in candidates:
        result = kmedoids.fasterpam(diss, clusters, init="build", random_state=seed, n_cpu=1)
        labels = np.asarray(result.labels, dtype=np.int64)
        score = float(kmedoids.silhouette(diss, labels, n_cpu=1)[0]) if clusters > 1 else float("nan")
        if best is None or score > best[0]:
            best = (score, clusters, labels, np.asarray(result.medoids, dtype=np.int64))
    score, clusters, labels, medoids = best
    sizes = np.bincount(labels, minlength=clusters)
    spread = np.array([diss[medoids[c], labels == c].sum() for c in range(clusters)])
    order = sorted(range(clusters), key=lambda c: (-sizes[c], spread[c]))
    relabel = np.empty(clusters, dtype=np.int64)
    relabel[order] = np.arange(clusters)
    return Consensus(
        medoid=int(medoids[order[0]]),
        labels=relabel[labels],
        cluster_sizes=tuple(int(sizes[c]) for c in order),
        k=int(clusters),
        silhouette=score,
    )
