"""A scripted grasp: reach the affordance region, close the hand, lift.

It proves each object graspable in this world (``python -m dexvip.sim.oracle``) and records the
demonstrations of the DAPG baseline, so it is a policy: ``OraclePolicy(task)(physics) -> action``.

How it works. At the first step of an episode it reads the object's affordance points (world frame), takes
their centroid as the grasp point and their main horizontal axis as the handle's axis, and chooses a hand
heading across that axis (the fingers wrap the handle), within the arm's yaw reach. Damped least-squares
inverse kinematics on the arm and wrist joints (MuJoCo Jacobians of the palm's grasp site, on a scratch copy
of the state) then gives joint targets for three hand placements: above the grasp point, at it, and lifted.
The episode runs through phases (fractions of the episode): approach above, descend, close the fingers,
lift. Actions are the joint targets mapped to [-1, 1].
"""

from __future__ import annotations

import dataclasses

import mujoco
import numpy as np

from dexvip.sim import adroit_model

IK_JOINTS = adroit_model.ARM_JOINTS + ("WRJ1", "WRJ0")


@dataclasses.dataclass(frozen=True)
class OracleParams:
    """Phase ends as fractions of the episode; offsets in metres (world z, or along the hand heading);
    headings in radians from world +y towards +x; finger targets in radians."""

    approach_end: float = 0.3
    descend_end: float = 0.5
    close_end: float = 0.7
    hover_height: float = 0.1
    grasp_height: float = 0.0
    forward_offset: float = 0.01
    lift_height: float = 0.15
    max_heading: float = 1.0
    finger_close: float = 1.4
    thumb_open: tuple[float, float, float, float, float] = (0.4, 0.2, 0.0, 0.0, 0.0)
    thumb_close: tuple[float, float, float, float, float] = (0.6, 1.2, 0.1, 0.4, -0.6)


def hand_orientation(heading: float) -> np.ndarray:
    """Rotation (columns: palm x, y, z in world) of a palm facing down with fingers along ``heading``."""
    fingers = np.array([np.sin(heading), np.cos(heading), 0.0])
    back = np.array([0.0, 0.0, 1.0])  # palm +y is the back of the hand: palm facing down
    return np.stack([np.cross(back, fingers), back, fingers], axis=1)


def grasp_heading(aff_points: np.ndarray, max_heading: float) -> float:
    """A finger heading across the main horizontal axis of the affordance points, within ±``max_heading``."""
    xy = aff_points[:, :2] - aff_points[:, :2].mean(axis=0)
    _, _, vt = np.linalg.svd(xy, full_matrices=False)
    axis = vt[0]
    across = np.array([-axis[1], axis[0]])
    heading = np.arctan2(across[0], across[1])
    # Both directions across the axis grasp alike: take the one nearer straight ahead (+y).
    if heading > np.pi / 2:
        heading -= np.pi
    elif heading < -np.pi / 2:
        heading += np.pi
    return float(np.clip(heading, -max_heading, max_heading))


class OraclePolicy:
    """Scripted grasping controller for one ``GraspTask`` world (see module docstring)."""

    def __init__(self, task, params: OracleParams = OracleParams()):
        self._task = task
        self._params = params
        self._episode_key = None

    def _setup(self, physics) -> None:
        model = physics.model.ptr
        self._scratch = mujoco.MjData(model)
        hand = self._task.hand
        joints = physics.bind([hand.mjcf_model.find("joint", j) for j in IK_JOINTS])
        self._ik_qpos = np.asarray(joints.qposadr)
        self._ik_dofs = np.asarray(joints.dofadr)
        self._ik_range = np.asarray(joints.range)
        self._site = physics.bind(hand.mjcf_model.find("site", "S_grasp")).element_id
        self._palm = physics.bind(hand.mjcf_model.find("body", "palm")).element_id
        all_joints = physics.bind(hand.joints)
        self._hand_qpos = np.asarray(all_joints.qposadr)
        self._hand_dofs = np.asarray(all_joints.dofadr)
        actuators = physics.bind(hand.actuators)
        self._gain = np.asarray(actuators.gainprm)[:, 0]
        self._bias = np.asarray(actuators.biasprm)[:, :2]

    def ctrl_for_pose(self, physics, joint_targets: np.ndarray) -> np.ndarray:
        """Actuator inputs that hold the hand at ``joint_targets`` (30, joint order) against gravity.

        The Adroit's actuators are affine, force = gain * ctrl + b0 + b1 * q (the arm's b1/gain is -0.4,
        so its ctrl is not the joint target); at rest the actuator force balances gravity (``qfrc_bias``).
        """
        data = self._scratch
        data.qpos[:] = physics.data.qpos
        data.qpos[self._hand_qpos] = joint_targets
        data.qvel[:] = 0.0
        mujoco.mj_forward(physics.model.ptr, data)
        gravity = data.qfrc_bias[self._hand_dofs]
        return (gravity - self._bias[:, 0] - self._bias[:, 1] * joint_targets) / self._gain

    def solve_ik(self, physics, position: np.ndarray, rotation: np.ndarray, iterations: int = 60) -> np.ndarray:
        """Arm and wrist joint targets placing the grasp site at ``position`` (world, m) with palm axes
        ``rotation``; from the current state, on a scratch copy."""
        model, data = physics.model.ptr, self._scratch
        data.qpos[:] = physics.data.qpos
        jacp = np.zeros((3, model.nv))
        jacr = np.zeros((3, model.nv))
        weight = 0.3  # metres per radian: trades orientation against position error
        for _ in range(iterations):
            mujoco.mj_kinematics(model, data)
            mujoco.mj_comPos(model, data)
            current = data.xmat[self._palm].reshape(3, 3)
            position_error = position - data.site_xpos[self._site]
            rotation_error = 0.5 * sum(np.cross(current[:, i], rotation[:, i]) for i in range(3))
            mujoco.mj_jacSite(model, data, jacp, jacr, self._site)
            jac = np.vstack([jacp[:, self._ik_dofs], weight * jacr[:, self._ik_dofs]])
            error = np.concatenate([position_error, weight * rotation_error])
            step = jac.T @ np.linalg.solve(jac @ jac.T + 1e-3 * np.eye(6), error)
            data.qpos[self._ik_qpos] = np.clip(data.qpos[self._ik_qpos] + step, self._ik_range[:, 0], self._ik_range[:, 1])
        return data.qpos[self._ik_qpos].copy()

    def _plan(self, physics) -> None:
        p = self._params
        aff = self._task.quantities.aff_points
        heading = grasp_heading(aff, p.max_heading)
        rotation = hand_orientation(heading)
        fingers = rotation[:, 2]
        grasp = aff.mean(axis=0) - p.forward_offset * fingers
        grasp[2] += p.grasp_height
        up = np.array([0.0, 0.0, 1.0])
        self._targets = [
            self.solve_ik(physics, grasp + p.hover_height * up, rotation),
            self.solve_ik(physics, grasp, rotation),
            self.solve_ik(physics, grasp + p.lift_height * up, rotation),
        ]
        self.heading = heading

    def _hand_targets(self, closing: float) -> np.ndarray:
        """Finger and thumb joint targets (the 22 joints after the arm and wrist), ``closing`` in [0, 1]."""
        p = self._params
        targets = dict.fromkeys(adroit_model.JOINTS[len(IK_JOINTS):], 0.0)
        for finger in ("FF", "MF", "RF", "LF"):
            for j in ("J2", "J1", "J0"):
                targets[finger + j] = closing * p.finger_close
        thumb = np.asarray(p.thumb_open) + closing * (np.asarray(p.thumb_close) - np.asarray(p.thumb_open))
        for j, value in zip(("THJ4", "THJ3", "THJ2", "THJ1", "THJ0"), thumb):
            targets[j] = value
        return np.array([targets[j] for j in adroit_model.JOINTS[len(IK_JOINTS):]])

    def __call__(self, physics) -> np.ndarray:
        """The action in [-1, 1]^30 for the current state of the task's world."""
        key = (id(physics), self._task.episode_yaw, self._task.objects.active_index)
        step = int(round(physics.data.time / self._task.control_timestep))
        if self._episode_key != key or step == 0:
            if not hasattr(self, "_scratch"):
                self._setup(physics)
            self._plan(physics)
            self._episode_key = key
        p = self._params
        t = step / self._task.config.episode_steps
        above, at, lifted = self._targets
        if t < p.approach_end:
            arm, closing = above, 0.0
        elif t < p.descend_end:
            s = (t - p.approach_end) / (p.descend_end - p.approach_end)
            arm, closing = above + s * (at - above), 0.0
        elif t < p.close_end:
            s = (t - p.descend_end) / (p.close_end - p.descend_end)
            arm, closing = at, s
        else:
            s = min(1.0, (t - p.close_end) / (1.0 - p.close_end) * 2.0)
            arm, closing = at + s * (lifted - at), 1.0
        pose = np.concatenate([arm, self._hand_targets(closing)])
        return self._task.action_from_ctrl(self.ctrl_for_pose(physics, pose))
