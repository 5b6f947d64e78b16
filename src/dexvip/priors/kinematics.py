"""The Adroit hand's 21 keypoints by MuJoCo forward kinematics, in the human keypoints' (MediaPipe) order.

The model is the simulator's own (:func:`dexvip.sim.adroit_model.adroit_hand_model`). Keypoint i of the Adroit
is the body or site that plays human keypoint i's role (:data:`ADROIT_KEYPOINTS`): knuckles and finger joints
are the origins of the bodies whose joints sit there, tips are the ``S_*tip`` sites, the thumb CMC is the
origin of ``thbase`` (THJ4/THJ3). The wrist keypoint is the WRJ1 pivot (origin of body ``wrist``) held fixed in
the palm, so the 21 points in the palm frame depend on the 22 finger joints only, never on the wrist or arm.

Frames. *Palm frame*: the axes of the Adroit's ``palm`` body (z along the fingers, x towards the index and
thumb, -y out of the palm), origin at the wrist keypoint. :meth:`AdroitHand.palm_rotation` maps any 21-point
hand (human or robot, in any frame) onto these axes: it builds the plane through wrist, index and ring knuckle
(:func:`dexvip.priors.keypoints.palm_frame`) and applies the fixed rotation between that plane frame and the
palm body that the Adroit's own keypoints give at rest.
"""

from __future__ import annotations

import mujoco
import numpy as np

from dexvip.priors.keypoints import NUM_KEYPOINTS, WRIST, palm_frame
from dexvip.sim.adroit_model import ARM_JOINTS, HAND_JOINTS, JOINTS, adroit_hand_model

WRIST_JOINTS = ("WRJ1", "WRJ0")
FINGER_JOINTS = tuple(name for name in HAND_JOINTS if name not in WRIST_JOINTS)
ARM_ROTATION_JOINTS = ("ARRx", "ARRy", "ARRz")

# Joints of each finger, root to tip (the grouping of the per-finger round-trip errors).
FINGER_JOINT_GROUPS = {
    "index": ("FFJ3", "FFJ2", "FFJ1", "FFJ0"),
    "middle": ("MFJ3", "MFJ2", "MFJ1", "MFJ0"),
    "ring": ("RFJ3", "RFJ2", "RFJ1", "RFJ0"),
    "little": ("LFJ4", "LFJ3", "LFJ2", "LFJ1", "LFJ0"),
    "thumb": ("THJ4", "THJ3", "THJ2", "THJ1", "THJ0"),
}

# (kind, name) of the Adroit element at each MediaPipe keypoint index.
ADROIT_KEYPOINTS = (
    ("wrist", "wrist"),
    ("body", "thbase"), ("body", "thhub"), ("body", "thdistal"), ("site", "S_thtip"),
    ("body", "ffknuckle"), ("body", "ffmiddle"), ("body", "ffdistal"), ("site", "S_fftip"),
    ("body", "mfknuckle"), ("body", "mfmiddle"), ("body", "mfdistal"), ("site", "S_mftip"),
    ("body", "rfknuckle"), ("body", "rfmiddle"), ("body", "rfdistal"), ("site", "S_rftip"),
    ("body", "lfknuckle"), ("body", "lfmiddle"), ("body", "lfdistal"), ("site", "S_lftip"),
)


class AdroitHand:
    """Forward kinematics of the Adroit's keypoints; joint vectors are (30,) in :data:`JOINTS` order (rad, m)."""

    def __init__(self, model: mujoco.MjModel | None = None):
        self.model = adroit_hand_model() if model is None else model
        self.data = mujoco.MjData(self.model)
        self.joint_qpos = np.array([self.model.joint(name).qposadr[0] for name in JOINTS])
        self.joint_range = np.array([self.model.joint(name).range for name in JOINTS], dtype=np.float64)
        self.finger_index = np.array([JOINTS.index(name) for name in FINGER_JOINTS])
        self.arm_index = np.array([JOINTS.index(name) for name in ARM_JOINTS])
        self.arm_rotation_index = np.array([JOINTS.index(name) for name in ARM_ROTATION_JOINTS])
        self.wrist_index = np.array([JOINTS.index(name) for name in WRIST_JOINTS])
        self._palm_body = self.model.body("palm").id
        self._forearm_body = self.model.body("forearm").id
        self._wrist_body = self.model.body("wrist").id
        kinds = [kind for kind, _ in ADROIT_KEYPOINTS]
        self._body_rows = np.array([i for i, kind in enumerate(kinds) if kind == "body"])
        self._body_ids = np.array([self.model.body(name).id for kind, name in ADROIT_KEYPOINTS if kind == "body"])
        self._site_rows = np.array([i for i, kind in enumerate(kinds) if kind == "site"])
        self._site_ids = np.array([self.model.site(name).id for kind, name in ADROIT_KEYPOINTS if kind == "site"])

        self._forward(np.zeros(len(JOINTS)))
        rest_palm_rot = self.data.xmat[self._palm_body].reshape(3, 3).copy()
        rest_palm_pos = self.data.xpos[self._palm_body].copy()
        # The wrist keypoint, fixed in the palm body (metres, palm body frame).
        self._wrist_in_palm = rest_palm_rot.T @ (self.data.xpos[self._wrist_body] - rest_palm_pos)
        self.forearm_rest_rotation = self.data.xmat[self._forearm_body].reshape(3, 3).copy()
        self.forearm_rest_position = self.data.xpos[self._forearm_body].copy()
        rest = self.keypoints_world(np.zeros(len(JOINTS)))
        # Rotation from the wrist/index/ring plane frame to the palm body axes (constant for the Adroit).
        self._plane_to_palm = palm_frame(rest).T @ rest_palm_rot
        self.rest_keypoints = self.finger_keypoints(np.zeros(len(FINGER_JOINTS)))

    def _forward(self, joints: np.ndarray) -> None:
        self.data.qpos[self.joint_qpos] = joints
        mujoco.mj_kinematics(self.model, self.data)

    def _gather(self) -> np.ndarray:
        points = np.empty((NUM_KEYPOINTS, 3))
        points[self._body_rows] = self.data.xpos[self._body_ids]
        points[self._site_rows] = self.data.site_xpos[self._site_ids]
        palm_rot = self.data.xmat[self._palm_body].reshape(3, 3)
        points[WRIST] = self.data.xpos[self._palm_body] + palm_rot @ self._wrist_in_palm
        return points

    def keypoints_world(self, joints: np.ndarray) -> np.ndarray:
        """The 21 keypoints (21, 3) in the world frame for a full (30,) joint vector."""
        self._forward(np.asarray(joints, dtype=np.float64))
        return self._gather()

    def palm_rotation_world(self, joints: np.ndarray) -> np.ndarray:
        """Orientation (3, 3) of the palm body in the world frame for a full (30,) joint vector."""
        self._forward(np.asarray(joints, dtype=np.float64))
        return self.data.xmat[self._palm_body].reshape(3, 3).copy()

    def finger_keypoints(self, finger_joints: np.ndarray) -> np.ndarray:
        """The 21 keypoints (21, 3) in the palm frame for the 22 finger joints (:data:`FINGER_JOINTS` order)."""
        joints = np.zeros(len(JOINTS))
        joints[self.finger_index] = finger_joints
        self._forward(joints)
        points = self._gather()
        palm_rot = self.data.xmat[self._palm_body].reshape(3, 3)
        return (points - points[WRIST]) @ palm_rot

    def palm_rotation(self, keypoints: np.ndarray) -> np.ndarray:
        """Rotation (3, 3) whose columns are the Adroit palm axes of a 21-point hand, in its input frame."""
        return palm_frame(keypoints) @ self._plane_to_palm

    def to_palm_frame(self, keypoints: np.ndarray) -> np.ndarray:
        """A 21-point hand (any frame) in the Adroit palm frame: wrist at the origin, palm body axes."""
        return (keypoints - keypoints[WRIST]) @ self.palm_rotation(keypoints)

    def forearm_rest_frame(self, world_points: np.ndarray) -> np.ndarray:
        """World points expressed in the forearm's frame at rest (arm joints zero): the retargeting input frame."""
        return (world_points - self.forearm_rest_position) @ self.forearm_rest_rotation

    def clip(self, joints: np.ndarray) -> np.ndarray:
        """A (30,) joint vector clipped to the joint ranges."""
        return np.clip(joints, self.joint_range[:, 0], self.joint_range[:, 1])
