"""Retargeting a 21-keypoint human hand onto the Adroit's 30 joints (order :data:`dexvip.sim.adroit_model.JOINTS`).

Both methods first put the hand in the Adroit palm frame (:meth:`AdroitHand.to_palm_frame`: wrist at the
origin, axes from the plane through wrist, index and ring knuckle), so their finger joints do not depend on
where the camera was. What a root-relative hand cannot tell, and what the methods do with it:

- Arm slides ARTx/ARTy/ARTz: no hand position survives "root-relative"; set to 0.
- Arm rotations ARRx/ARRy/ARRz: the palm's orientation in the input frame (read as the forearm's rest frame),
  as intrinsic x-y-z angles clipped to the joint ranges (the paper's "palmar plane gives the arm's
  orientation"). It depends on the camera, and R_pose ignores the arm's azimuth and elevation (Sec. 3.2).
- Wrist WRJ1/WRJ0: without a forearm keypoint the palm's orientation cannot be split between arm and wrist;
  the arm carries all of it and the wrist is set to 0.

(a) :class:`AnalyticRetargeter`, the paper's method (Supp. D): parent-relative frames walked down the Adroit's
kinematic tree; at each joint the child bone's azimuth and elevation in the parent's frame are the joint
angles (the components a revolute joint cannot take, e.g. a finger's sideways bend at the PIP, are ignored);
each angle is clipped to its range before the child frame is built, so children see the frame the robot
really has. The little-finger metacarpal LFJ4, which the human hand lacks, is set to a fixed share (the paper:
0.25) of the little finger's knuckle elevation, and the little finger's other joints are read in the frame
that LFJ4 leaves.

(b) :class:`OptimisationRetargeter`: the 22 finger joints, within their ranges, that make the Adroit's bones
(MuJoCo forward kinematics of the simulator's model) point like the human's: residual per bone = the robot
bone's length × (robot unit direction − human unit direction), i.e. the human bone directions scaled to the
robot's bone lengths (metres), scipy ``least_squares`` (trust-region reflective). Start: the previous frame's
solution in a video (warm start), otherwise the analytic solution.
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import least_squares
from scipy.spatial.transform import Rotation

from dexvip.priors.keypoints import FINGER_CHAINS, check_keypoints
from dexvip.priors.kinematics import AdroitHand
from dexvip.sim.adroit_model import JOINTS

RETARGET_METHODS = ("analytic", "optimisation")

# Human bones (parent keypoint, child keypoint) matched by the optimisation: three per finger.
MATCHED_BONES = tuple(
    (chain[i], chain[i + 1]) for chain in FINGER_CHAINS.values() for i in range(len(chain) - 1)
)


def _rot_x(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def _rot_y(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def _rot_z(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _unit(vector: np.ndarray) -> np.ndarray:
    return vector / np.linalg.norm(vector)


def arm_and_wrist(hand: AdroitHand, keypoints: np.ndarray) -> np.ndarray:
    """A (30,) joint vector with only the arm rotations set: the palm orientation in the input frame."""
    joints = np.zeros(len(JOINTS))
    angles = Rotation.from_matrix(hand.palm_rotation(keypoints)).as_euler("XYZ")
    joints[hand.arm_rotation_index] = angles
    return hand.clip(joints)


class AnalyticRetargeter:
    """The paper's azimuth/elevation retargeting (Supp. D); ``little_metacarpal_ratio`` is its 0.25."""

    def __init__(self, hand: AdroitHand, little_metacarpal_ratio: float):
        self.hand = hand
        self.little_metacarpal_ratio = float(little_metacarpal_ratio)
        model = hand.model
        self._range = {name: hand.joint_range[JOINTS.index(name)] for name in JOINTS}
        # Rest orientation of the thumb base and axis of LFJ4, in the palm frame (both bodies hang off the palm).
        self._thumb_base = _body_rotation_in_palm(model, "thbase")
        self._lfj4_axis = _body_rotation_in_palm(model, "lfmetacarpal") @ model.joint("LFJ4").axis

    def _clip(self, name: str, angle: float) -> float:
        low, high = self._range[name]
        return float(np.clip(angle, low, high))

    def retarget(self, keypoints: np.ndarray) -> np.ndarray:
        """Joint angles (30,) in :data:`JOINTS` order for a (21, 3) right hand in any frame."""
        keypoints = check_keypoints(keypoints, "hand pose")
        points = self.hand.to_palm_frame(keypoints)
        angles: dict[str, float] = {}
        for finger, prefix in (("index", "FF"), ("middle", "MF"), ("ring", "RF")):
            self._finger(points, FINGER_CHAINS[finger], prefix, np.eye(3), angles)
        chain = FINGER_CHAINS["little"]
        # "Elevation at the little knuckle": its proximal phalanx's elevation in the palm frame.
        proximal = _unit(points[chain[1]] - points[chain[0]])
        knuckle_elevation = np.arctan2(-proximal[1], np.hypot(proximal[0], proximal[2]))
        angles["LFJ4"] = self._clip("LFJ4", self.little_metacarpal_ratio * knuckle_elevation)
        metacarpal = Rotation.from_rotvec(angles["LFJ4"] * _unit(self._lfj4_axis)).as_matrix()
        self._finger(points, chain, "LF", metacarpal, angles)
        self._thumb(points, angles)
        joints = arm_and_wrist(self.hand, keypoints)
        for name, value in angles.items():
            joints[JOINTS.index(name)] = value
        return joints

    def _finger(self, points: np.ndarray, chain: tuple[int, ...], prefix: str, frame: np.ndarray,
                angles: dict[str, float]) -> None:
        """Index/middle/ring/little: J3 abduction (about y) then J2, J1, J0 flexion (about x, towards -y)."""
        local = frame.T @ _unit(points[chain[1]] - points[chain[0]])
        angles[f"{prefix}J3"] = self._clip(f"{prefix}J3", np.arctan2(local[0], local[2]))
        angles[f"{prefix}J2"] = self._clip(f"{prefix}J2", np.arctan2(-local[1], np.hypot(local[0], local[2])))
        frame = frame @ _rot_y(angles[f"{prefix}J3"]) @ _rot_x(angles[f"{prefix}J2"])
        for joint, (start, end) in zip(("J1", "J0"), ((chain[1], chain[2]), (chain[2], chain[3]))):
            local = frame.T @ _unit(points[end] - points[start])
            angles[prefix + joint] = self._clip(prefix + joint, np.arctan2(-local[1], local[2]))
            frame = frame @ _rot_x(angles[prefix + joint])

    def _thumb(self, points: np.ndarray, angles: dict[str, float]) -> None:
        """THJ4 (about -z of the thumb base) and THJ3 (x): azimuth and polar angle of the metacarpal;
        THJ2 (x) and THJ1 (y) from the proximal phalanx; THJ0 (y) from the distal phalanx."""
        cmc, mcp, ip, tip = FINGER_CHAINS["thumb"]
        frame = self._thumb_base
        local = frame.T @ _unit(points[mcp] - points[cmc])
        angles["THJ4"] = self._clip("THJ4", np.arctan2(-local[0], -local[1]))
        angles["THJ3"] = self._clip("THJ3", np.arctan2(np.hypot(local[0], local[1]), local[2]))
        frame = frame @ _rot_z(-angles["THJ4"]) @ _rot_x(angles["THJ3"])
        local = frame.T @ _unit(points[ip] - points[mcp])
        angles["THJ2"] = self._clip("THJ2", np.arctan2(-local[1], local[2]))
        angles["THJ1"] = self._clip("THJ1", np.arctan2(local[0], np.hypot(local[1], local[2])))
        frame = frame @ _rot_x(angles["THJ2"]) @ _rot_y(angles["THJ1"])
        local = frame.T @ _unit(points[tip] - points[ip])
        angles["THJ0"] = self._clip("THJ0", np.arctan2(local[0], local[2]))


def _body_rotation_in_palm(model, body: str) -> np.ndarray:
    """Rest rotation of a body that is a direct child of ``palm``, in the palm frame."""
    if model.body(model.body(body).parentid[0]).name != "palm":
        raise ValueError(f"Adroit model: body '{body}' is expected to hang off the palm")
    quat = model.body(body).quat  # (w, x, y, z)
    return Rotation.from_quat(quat, scalar_first=True).as_matrix()


class OptimisationRetargeter:
    """Least-squares fit of the 22 finger joints to the human bone directions (see module docstring)."""

    def __init__(self, hand: AdroitHand, analytic: AnalyticRetargeter, tolerance: float = 1e-10,
                 max_evaluations: int = 2000):
        self.hand = hand
        self.analytic = analytic
        self.tolerance = tolerance
        self.max_evaluations = max_evaluations
        self._lower = hand.joint_range[hand.finger_index, 0]
        self._upper = hand.joint_range[hand.finger_index, 1]
        self._parents = np.array([p for p, _ in MATCHED_BONES])
        self._children = np.array([c for _, c in MATCHED_BONES])
        rest = hand.rest_keypoints
        self._robot_lengths = np.linalg.norm(rest[self._children] - rest[self._parents], axis=1)

    def _directions(self, points: np.ndarray) -> np.ndarray:
        bones = points[self._children] - points[self._parents]
        return bones / np.linalg.norm(bones, axis=1, keepdims=True)

    def residuals(self, finger_joints: np.ndarray, human_directions: np.ndarray) -> np.ndarray:
        """Per-bone displacement (metres) between robot bones and human directions at robot lengths."""
        robot = self._directions(self.hand.finger_keypoints(finger_joints))
        return ((robot - human_directions) * self._robot_lengths[:, None]).ravel()

    def retarget(self, keypoints: np.ndarray, initial: np.ndarray | None = None) -> np.ndarray:
        """Joint angles (30,) for a (21, 3) right hand; ``initial`` (30,) warm-starts the fingers."""
        keypoints = check_keypoints(keypoints, "hand pose")
        start = self.analytic.retarget(keypoints) if initial is None else np.asarray(initial, dtype=np.float64)
        x0 = np.clip(start[self.hand.finger_index], self._lower, self._upper)
        human = self._directions(self.hand.to_palm_frame(keypoints))
        fit = least_squares(self.residuals, x0, bounds=(self._lower, self._upper), args=(human,),
                            method="trf", ftol=self.tolerance, xtol=self.tolerance, gtol=self.tolerance,
                            max_nfev=self.max_evaluations)
        joints = arm_and_wrist(self.hand, keypoints)
        joints[self.hand.finger_index] = fit.x
        return joints

    def retarget_sequence(self, keypoint_sequence: np.ndarray) -> np.ndarray:
        """Joint angles (N, 30) for consecutive video frames, each fit warm-started from the previous one."""
        solutions = []
        previous = None
        for keypoints in keypoint_sequence:
            previous = self.retarget(keypoints, previous)
            solutions.append(previous)
        return np.array(solutions).reshape(-1, len(JOINTS))


def make_retargeter(method: str, hand: AdroitHand, little_metacarpal_ratio: float):
    """The retargeter for ``method`` ("analytic" or "optimisation")."""
    analytic = AnalyticRetargeter(hand, little_metacarpal_ratio)
    if method == "analytic":
        return analytic
    if method == "optimisation":
        return OptimisationRetargeter(hand, analytic)
    raise ValueError(f"unknown retargeting method {method!r} (choose from {', '.join(RETARGET_METHODS)})")

