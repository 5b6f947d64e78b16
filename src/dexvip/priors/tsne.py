"""TSNE of human and robot hand poses per object (the paper's Supp. C figure), saved as a PNG.

Human poses: the 21 keypoints in the Adroit palm frame, divided by the hand's palm length (wrist to middle
knuckle) so that hand size does not separate them, flattened (63 values). Robot poses: the 24 hand joints
(radians; the arm is left out as in R_pose). By default the robot panel shows the retargeted poses of a build;
given the final poses of a trained agent (``joint_pos`` (M, 30) and ``object`` (M,) arrays in an .npz), it
shows those instead, as the paper does. Each object has one colour; medoids are drawn as stars.
"""

from __future__ import annotations

import os
import zipfile
from pathlib import Path

import numpy as np

from dexvip.priors.consensus import HAND_JOINT_INDEX
from dexvip.priors.io import write_with_buffer
from dexvip.priors.keypoints import MIDDLE_MCP, WRIST
from dexvip.priors.pipeline import RetargetedPoses
from dexvip.priors.records import InputError


def human_features(keypoints: np.ndarray) -> np.ndarray:
    """(N, 63) size-normalised keypoints of (N, 21, 3) palm-frame hands."""
    palm = np.linalg.norm(keypoints[:, MIDDLE_MCP] - keypoints[:, WRIST], axis=1)
    return (keypoints / palm[:, None, None]).reshape(len(keypoints), -1)


def embed(features: np.ndarray, seed: int, perplexity: float) -> np.ndarray:
    """2-D TSNE embedding (N, 2); the perplexity is capped below the number of points."""
    from sklearn.manifold import TSNE

    perplexity = min(perplexity, max(1.0, (len(features) - 1) / 3.0))
    return TSNE(n_components=2, perplexity=perplexity, init="pca", random_state=seed).fit_transform(features)


def load_agent_poses(path: str | os.PathLike) -> tuple[np.ndarray, np.ndarray]:
    """(joint_pos (M, 30), object (M,)) from an .npz of a trained agent's final poses."""
    path = Path(path)
    try:
        with np.load(path, allow_pickle=False) as data:
            joints, objects = data["joint_pos"].astype(np.float64), data["object"].astype(str)
    except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile) as error:
        raise InputError(f"{path}: expected an .npz with 'joint_pos' (M, 30) and 'object' (M,) "
                         f"({type(error).__name__})") from None
    if joints.ndim != 2 or joints.shape[1] != 30 or len(objects) != len(joints):
        raise InputError(f"{path}: 'joint_pos' has shape {joints.shape} for {len(objects)} object names")
    return joints, objects


def plot_tsne(poses: RetargetedPoses, path: str | os.PathLike, seed: int, perplexity: float,
              agent_poses: tuple[np.ndarray, np.ndarray] | None = None) -> Path:
    """Write the two-panel TSNE figure (human | robot) to ``path`` (PNG) atomically."""
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib import pyplot as plt

    if len(poses.objects) < 3:
        raise InputError("TSNE needs at least 3 poses")
    human_xy = embed(human_features(poses.keypoints.astype(np.float64)), seed, perplexity)
    if agent_poses is None:
        robot_joints, robot_objects, robot_medoid = poses.joints, poses.objects, poses.medoid
        robot_title = "robot poses (retargeted)"
    else:
        robot_joints, robot_objects = agent_poses
        robot_medoid = np.zeros(len(robot_objects), dtype=bool)
        robot_title = "robot poses (agent)"
    robot_xy = embed(np.asarray(robot_joints, dtype=np.float64)[:, HAND_JOINT_INDEX], seed, perplexity)

    names = sorted(set(poses.objects.tolist()) | set(np.asarray(robot_objects).tolist()))
    colours = {name: plt.get_cmap("tab20" if i < 20 else "tab20b")(i % 20) for i, name in enumerate(names)}
    figure, axes = plt.subplots(1, 2, figsize=(13, 6))
    for axis, xy, objects, medoid, title in (
            (axes[0], human_xy, poses.objects, poses.medoid, "human hand poses"),
            (axes[1], robot_xy, np.asarray(robot_objects), robot_medoid, robot_title)):
        for name in names:
            mask = objects == name
            axis.scatter(xy[mask, 0], xy[mask, 1], s=14, color=colours[name], label=name)
            star = mask & medoid
            axis.scatter(xy[star, 0], xy[star, 1], s=140, marker="*", color=colours[name], edgecolors="black")
        axis.set_title(title)
        axis.set_xticks([])
        axis.set_yticks([])
    handles, labels = axes[0].get_legend_handles_labels()
    figure.legend(handles, labels, loc="center right", fontsize=8, markerscale=1.5)
    figure.suptitle("TSNE over hand poses (stars: consensus medoids)")
    figure.tight_layout(rect=(0, 0, 0.86, 1))
    written = write_with_buffer(path, lambda buffer: figure.savefig(buffer, format="png", dpi=110))
    plt.close(figure)
    return written
