"""The 21 hand keypoints: their order, their tree, the palm frame, mirroring and joint-order conversion.

Every hand pose in this package is an array of shape (21, 3), in metres, in MediaPipe's 21-point order (the
OpenPose/"panoptic" hand order; the order of ``keypoints_right.npy`` and of MANO-convention keypoint sets):

    0 wrist
    1 thumb CMC   2 thumb MCP   3 thumb IP    4 thumb tip
    5 index MCP   6 index PIP   7 index DIP   8 index tip
    9 middle MCP 10 middle PIP 11 middle DIP 12 middle tip
   13 ring MCP   14 ring PIP   15 ring DIP   16 ring tip
   17 little MCP 18 little PIP 19 little DIP 20 little tip

FrankMocap's per-frame joint positions (``pred_joints_smpl``, ``pred_joints_img``) are published in this same
order (FrankMocap ``docs/joint_order.md``: its SMPL-X hand joints are reordered "smplx_hand_to_panoptic" before
output). What differs is SMPL-X's own hand order, which FrankMocap uses for its joint *angles*
(``pred_hand_pose``) and which raw SMPL-X/MANO joint regressors return: wrist; index 1-3; middle 1-3; little
1-3; ring 1-3; thumb 1-3 (15 joints after the wrist, thumb last, little before ring), then the five tips in
thumb, index, middle, ring, little order. :data:`SMPLX_TO_MEDIAPIPE` converts that order.
"""

from __future__ import annotations

import numpy as np

from dexvip.errors import UserError

NUM_KEYPOINTS = 21

KEYPOINT_NAMES = (
    "wrist",
    "thumb_cmc", "thumb_mcp", "thumb_ip", "thumb_tip",
    "index_mcp", "index_pip", "index_dip", "index_tip",
    "middle_mcp", "middle_pip", "middle_dip", "middle_tip",
    "ring_mcp", "ring_pip", "ring_dip", "ring_tip",
    "little_mcp", "little_pip", "little_dip", "little_tip",
)

WRIST = 0
INDEX_MCP = 5
MIDDLE_MCP = 9
RING_MCP = 13

# Parent of each keypoint in the hand's kinematic tree (the wrist has none).
PARENTS = (-1, 0, 1, 2, 3, 0, 5, 6, 7, 0, 9, 10, 11, 0, 13, 14, 15, 0, 17, 18, 19)

# Keypoint chains from the palm to each fingertip, in MediaPipe indices.
FINGER_CHAINS = {
    "thumb": (1, 2, 3, 4),
    "index": (5, 6, 7, 8),
    "middle": (9, 10, 11, 12),
    "ring": (13, 14, 15, 16),
    "little": (17, 18, 19, 20),
}

# The 20 bones (parent, child) of the tree.
BONES = tuple((PARENTS[child], child) for child in range(1, NUM_KEYPOINTS))

# Position i of the MediaPipe order is joint SMPLX_TO_MEDIAPIPE[i] of SMPL-X's hand order
# (wrist, index1-3, middle1-3, little1-3, ring1-3, thumb1-3, tips thumb/index/middle/ring/little).
SMPLX_TO_MEDIAPIPE = (0, 13, 14, 15, 16, 1, 2, 3, 17, 4, 5, 6, 18, 10, 11, 12, 19, 7, 8, 9, 20)


class KeypointError(UserError):
    """A keypoint array that is not a usable hand pose (shape, NaN, degenerate palm)."""


def check_keypoints(keypoints: np.ndarray, what: str) -> np.ndarray:
    """``keypoints`` as a float64 (21, 3) array; raises :class:`KeypointError` naming ``what`` otherwise."""
    array = np.asarray(keypoints, dtype=np.float64)
    if array.shape != (NUM_KEYPOINTS, 3):
        raise KeypointError(f"{what}: expected 21 keypoints of 3 coordinates, got shape {array.shape}")
    if not np.all(np.isfinite(array)):
        raise KeypointError(f"{what}: keypoints contain NaN or infinite values")
    return array


def palm_frame(keypoints: np.ndarray) -> np.ndarray:
    """Rotation (3, 3) whose columns are the palm axes of a right hand, in the keypoints' frame.

    The palm is the plane through the wrist, the index knuckle and the ring knuckle (DexVIP Supp. D).
    Axes: z from the wrist towards the midpoint of the two knuckles (along the fingers), y the plane's normal
    on the back of the hand (dorsal), x = y × z towards the index/thumb side. For a mirrored (left) hand the
    same construction yields the mirror image, which is why left hands are mirrored before use.
    """
    rel = keypoints - keypoints[WRIST]
    index, ring = rel[INDEX_MCP], rel[RING_MCP]
    normal = np.cross(ring, index)
    norm = np.linalg.norm(normal)
    if norm < 1e-12:
        raise KeypointError("degenerate palm: wrist, index knuckle and ring knuckle are collinear")
    y = normal / norm
    z = index + ring
    z = z - y * (z @ y)
    z = z / np.linalg.norm(z)
    return np.stack([np.cross(y, z), y, z], axis=1)


def canonicalise(keypoints: np.ndarray) -> np.ndarray:
    """Keypoints in the palm frame of :func:`palm_frame`, wrist at the origin (metres).

    The result does not depend on the input frame: any rotation and translation of the input gives the same
    output, so keypoints from a camera and keypoints already in a wrist frame can be compared directly.
    """
    return (keypoints - keypoints[WRIST]) @ palm_frame(keypoints)


def mirror(keypoints: np.ndarray) -> np.ndarray:
    """A left hand reflected into a right hand (x negated in the keypoints' own frame)."""
    mirrored = np.array(keypoints, dtype=np.float64, copy=True)
    mirrored[:, 0] *= -1.0
    return mirrored


def bone_lengths(keypoints: np.ndarray) -> np.ndarray:
    """Lengths (20,) of :data:`BONES`, metres; rotation-invariant, so usable across frames."""
    parents = np.array([p for p, _ in BONES])
    children = np.array([c for _, c in BONES])
    return np.linalg.norm(keypoints[..., children, :] - keypoints[..., parents, :], axis=-1)


def smplx_to_mediapipe(joints: np.ndarray) -> np.ndarray:
    """21 joints in SMPL-X's hand order (see module docstring) reordered to the MediaPipe order."""
    return np.asarray(joints)[list(SMPLX_TO_MEDIAPIPE)]
