"""A scripted grasp: reach the affordance region, close the hand, lift.

It proves each object graspable in this world (``python -m dexvip.evaluation.oracle_lift``) and records the
demonstrations of the DAPG baseline, so it is a policy: ``OraclePolicy(task, params)(physics) -> action``.

How it works. At the first step of an episode it plans from the object's geometry only (world frame; no rule
names an object, so a new mesh gets a grasp too):
- the grasp axis is the main horizontal axis of the affordance points (a handle's length); affordance points
  spread about evenly in x and y (a round region) have none;
- the grasp type follows from the object's height and the region's extents along and across
  that axis (``choose_grasp_type``, first match wins):
  pinch (flat object, at most ``flat_height``, whose region is at least ``pinch_min_width`` wide and not
  handle-like): the closed thumb's tip goes just behind the region's near side, the fingers hook down beyond
  its far side and squeeze it against the thumb;
  cup (round region at most ``round_max_width`` wide and no taller than wide): the knuckles just behind the
  region's centre, the fingers tilted down so they curl over its far side below the equator, the thumb under
  the palm's heel on the near side;
  wrap otherwise (handles, and tall bodies): palm down, fingers across the region's axis, thumb opposed.
  A side wrap (palm facing sideways round a tall body) is not among them: the arm turns the palm at most about
  1.1 rad from facing down, not the 1.57 rad it needs, and the turned hand lifted none of 40 episodes of the
  four tall objects (cup, bottle, flashlight, wine glass), where the palm-down wrap lifts the cup;
- the grasp point lies on the affordance region, slid along that axis towards the object's centre of mass (a
  hand holding a handle near the mass needs less grip against the object's turning), at the mean height of the
  affordance points there, capped so the palm stays above the object's top;
- the heading (finger direction) is across the grasp axis, or towards the object for a round region. The
  arm's reach in heading is limited (the arm's yaw joint pivots 0.7 m behind the hand, the lateral slide
  spans 0.5 m; about -0.65 to +1.0 rad palm down), so headings up to ``heading_tolerance`` from the wanted
  one are tried outwards from it, palm down, and the first placement inverse kinematics reaches is taken;
  when it misses the wanted heading by more than ``turn_miss``, the search is repeated with the fingers tilted
  down by the next of ``pitches`` (tilting widens the reach) and the nearest heading wins. When none is
  reachable (a handle pointing at the arm), the body around the centre of mass is grasped instead.
Damped least-squares inverse kinematics on the arm and wrist joints (MuJoCo Jacobians of a palm-frame point:
the grasp site ``S_grasp``, the pinch's thumb tip or the cup's knuckle point, on a scratch copy of the state)
gives the arm's keyframes: above the grasp, at it, and lifted. The episode runs through phases (fractions of the
episode): approach, descend while the thumb closes, close the fingers, lift, hold. Actions are the actuator
inputs that hold those joint targets against gravity, mapped to [-1, 1].

Those rules give the preferred plan; what they cannot judge is how the contact physics turns out (a fingertip
landing on a phone's top, a mug turning out of the wrap). So before acting, up to ``trials`` candidate plans
are simulated to the episode's end on a copy of the world's state, stepped exactly as the world steps: the
rules' own plan first, then with each grasp type the region and the body around the centre of mass at each
wrap pitch, the region with the wanted heading turned either way, and the region lifted less high (the
``trial_*`` parameters). The first that ends lifted is executed; none lifting, the one lifted longest. The
oracle reads the simulator anyway (it is privileged by design: a proof of graspability and a demonstrator),
so using the world as its own model is within its role; a policy never does this.

``python -m dexvip.evaluation.oracle_lift`` runs it on an object set over evenly spaced yaws and prints
per-object lift rates (config ``conf/oracle.yaml``, Hydra overrides on the command line, e.g. ``objects=quick yaws=4``).
"""

from __future__ import annotations

import dataclasses
import enum
from collections.abc import Sequence

import mujoco
import numpy as np
from omegaconf import OmegaConf

from dexvip.sim import adroit_model
from dexvip.sim.environment import legacy_substeps

IK_JOINTS = adroit_model.ARM_JOINTS + ("WRJ1", "WRJ0")
FINGERS = ("FF", "MF", "RF", "LF")
THUMB_JOINTS = ("THJ4", "THJ3", "THJ2", "THJ1", "THJ0")
UP = np.array([0.0, 0.0, 1.0])


class GraspType(enum.StrEnum):
    """The hand's grasps (module docstring: how one is chosen)."""

    PINCH = "pinch"
    CUP = "cup"
    WRAP = "wrap"


@dataclasses.dataclass
class OracleParams:
    """Phase ends as fractions of the episode; lengths in metres (world z, or along the grasp axis); headings
    in radians from world +y (the fingers' rest direction) towards +x; joint targets in radians. Every field is
    documented in ``conf/oracle.yaml``."""

    approach_end: float = 0.25
    descend_end: float = 0.45
    fingers_start: float = 0.45
    fingers_end: float = 0.55
    thumb_start: float = 0.25
    thumb_end: float = 0.45
    lift_start: float = 0.57
    lift_end: float = 0.75
    hover_height: float = 0.1
    grasp_height: float = 0.0
    back_offset: float = 0.03
    depth_offset: float = 1.0
    lift_height: float = 0.15
    palm_depth: float = 0.04
    axis_aspect: float = 1.8
    half_hand_width: float = 0.04
    heading_step: float = 0.05
    reach_tolerance: float = 0.015
    heading_tolerance: float = 1.0
    pitches: tuple[float, ...] = (0.0, 0.5)
    turn_miss: float = 0.3
    finger_close: tuple[float, float, float] = (1.6, 1.6, 1.6)
    thumb_open: tuple[float, float, float, float, float] = (0.4, 0.2, 0.0, 0.0, 0.0)
    thumb_close: tuple[float, float, float, float, float] = (0.6, 1.2, 0.1, 0.4, -0.6)
    flat_height: float = 0.07
    flat_max_elongation: float = 4.5
    pinch_min_width: float = 0.04
    round_max_width: float = 0.11
    pinch_height_fraction: float = 0.25
    pinch_min_height: float = 0.008
    pinch_clearance: float = 0.006
    pinch_pitch: float = 0.7
    pinch_preshape: tuple[float, float, float] = (0.8, 0.0, 0.0)
    pinch_fingers: tuple[float, float, float] = (1.4, 0.6, 0.4)
    pinch_thumb: tuple[float, float, float, float, float] = (0.6, 1.2, 0.1, 0.4, -0.6)
    cup_gap: float = 0.01
    cup_ahead: float = 0.01
    cup_pitch: float = 0.5
    cup_fingers: tuple[float, float, float] = (1.6, 1.6, 1.6)
    cup_thumb: tuple[float, float, float, float, float] = (0.5, 1.3, 0.26, 0.5, -1.2)
    trials: int = 24
    trial_turns: tuple[float, ...] = (0.4, -0.4, 0.8, -0.8)
    trial_lift_height: float = 0.07

    @classmethod
    def from_config(cls, node) -> OracleParams:
        """From the ``oracle`` node of ``conf/oracle.yaml`` (a DictConfig or a dict; its lists become tuples)."""
        fields = OmegaConf.to_container(node) if OmegaConf.is_config(node) else dict(node)
        return cls(**{k: tuple(v) if isinstance(v, list) else v for k, v in fields.items()})


@dataclasses.dataclass(frozen=True)
class RegionShape:
    """What the grasp type is chosen from (m, world frame): the object's height above the table; the
    affordance region's horizontal extents along and across its main axis (any two orthogonal axes for a
    round region), its vertical extent, and whether it has a main axis."""

    object_height: float
    length: float
    width: float
    height: float
    round: bool


@dataclasses.dataclass(frozen=True)
class Trial:
    """A plan simulated to the episode's end on a copy of the state: whether the object ended lifted, for how
    many control steps it was lifted, and the final ``qpos``."""

    plan: GraspPlan
    lifted: bool
    lifted_steps: int
    qpos: np.ndarray


@dataclasses.dataclass(frozen=True)
class GraspPlan:
    """Where the oracle grasps (world frame): grasp point (m), heading (rad), the grasp axis (unit x/y, None
    for a round region), the grasp type, and whether the placement was reachable."""

    point: np.ndarray
    heading: float
    axis: np.ndarray | None
    reachable: bool
    grasp_type: GraspType = GraspType.WRAP


def hand_orientation(heading: float, pitch: float = 0.0) -> np.ndarray:
    """Rotation (columns: palm x, y, z in world) of a palm facing down with fingers along ``heading`` (rad),
    the fingers then tilted ``pitch`` (rad) down."""
    forward = np.array([np.sin(heading), np.cos(heading), 0.0])
    up = np.array([0.0, 0.0, 1.0])
    fingers = np.cos(pitch) * forward - np.sin(pitch) * up
    back = np.cos(pitch) * up + np.sin(pitch) * forward  # palm +y is the back of the hand
    return np.stack([np.cross(back, fingers), back, fingers], axis=1)


def grasp_axis(aff_points: np.ndarray, aspect: float) -> np.ndarray | None:
    """Unit main horizontal axis of the affordance points (world x/y), or None for a round region."""
    xy = aff_points[:, :2] - aff_points[:, :2].mean(axis=0)
    _, spread, vt = np.linalg.svd(xy, full_matrices=False)
    if spread[0] < aspect * spread[1]:
        return None
    return vt[0]


def region_shape(aff_points: np.ndarray, object_height: float, aspect: float) -> RegionShape:
    """The region's extents (m) along and across its main horizontal axis (any two orthogonal axes if round)."""
    axis = grasp_axis(aff_points, aspect)
    along = np.array([1.0, 0.0]) if axis is None else axis
    xy = aff_points[:, :2]
    length = float(np.ptp(xy @ along))
    width = float(np.ptp(xy @ np.array([-along[1], along[0]])))
    height = float(np.ptp(aff_points[:, 2]))
    return RegionShape(object_height, max(length, width), min(length, width), height, axis is None)


def choose_grasp_type(shape: RegionShape, params: OracleParams) -> GraspType:
    """Geometric rules, first match: a flat object whose region is wide and not handle-like -> pinch; a round
    region the hand spans, no taller than wide (a cap, not a band) -> cup; else the palm-down wrap (handles,
    tall bodies, and whatever the others miss)."""
    if (
        shape.object_height <= params.flat_height
        and shape.width >= params.pinch_min_width
        and shape.length < params.flat_max_elongation * shape.width
    ):
        return GraspType.PINCH
    if shape.round and shape.length <= params.round_max_width and shape.height <= shape.length:
        return GraspType.CUP
    return GraspType.WRAP


def grasp_point(
    aff_points: np.ndarray, axis: np.ndarray | None, com: np.ndarray, top: float, params: OracleParams
) -> np.ndarray:
    """The point the grasp site goes to (world, m): on the affordance region's axis nearest the centre of mass,
    at the mean height of the region's points there, at least ``palm_depth`` below the object's ``top``."""
    centre = aff_points.mean(axis=0)
    if axis is None:
        point, near = centre.copy(), aff_points
    else:
        along = (aff_points[:, :2] - centre[:2]) @ axis
        low, high = along.min() + params.half_hand_width, along.max() - params.half_hand_width
        wanted = float((com[:2] - centre[:2]) @ axis)
        s = 0.5 * (low + high) if low > high else float(np.clip(wanted, low, high))
        near = aff_points[np.abs(along - s) <= params.half_hand_width]
        near = near if len(near) else aff_points
        point = centre.copy()
        point[:2] = centre[:2] + s * axis
    point[2] = min(near[:, 2].mean() + params.grasp_height, top - params.palm_depth)
    return point


def heading_candidates(axis: np.ndarray | None, toward: float, step: float) -> np.ndarray:
    """Headings (rad, in (-pi, pi]) sorted by how far they are from the wanted one: across ``axis`` (either way),
    or ``toward`` (the direction from the arm to the object) for a round region."""
    headings = np.arange(-np.pi, np.pi, step)
    return headings[np.argsort(heading_distance(headings, axis, toward), kind="stable")]


def heading_distance(headings: np.ndarray, axis: np.ndarray | None, toward: float) -> np.ndarray:
    """How far (rad) each heading is from the wanted one (see ``heading_candidates``)."""
    if axis is None:
        return np.abs(np.angle(np.exp(1j * (np.asarray(headings) - toward))))
    across = np.arctan2(-axis[1], axis[0])  # heading of the direction perpendicular to the axis
    # Either way across grasps alike: angles are compared modulo pi.
    return np.abs(np.angle(np.exp(2j * (np.asarray(headings) - across)))) / 2.0


def body_points(asset, object_pos: np.ndarray, object_rotation: np.ndarray, com: np.ndarray, radius: float):
    """The object's piece vertices (world, m) within ``radius`` of the centre of mass horizontally: the body
    a hand grasps when the affordance region is out of reach."""
    vertices = np.concatenate(asset.pieces) @ object_rotation.T + object_pos
    near = np.linalg.norm(vertices[:, :2] - com[:2], axis=1) <= radius
    return vertices[near] if near.sum() >= 4 else vertices


class OraclePolicy:
    """Scripted grasping controller for one ``GraspTask`` world (see module docstring).

    Call it once per control step with the world's physics; it plans anew whenever an episode starts.
    """

    def __init__(self, task, params: OracleParams):
        self._task = task
        self._params = params
        self._episode_key = None
        self._scratch = None
        self.plan: GraspPlan | None = None
        self.trials: list[Trial] = []  # this episode's, in the order tried

    def _setup(self, physics) -> None:
        model = physics.model.ptr
        self._scratch = mujoco.MjData(model)
        self._trial_data = mujoco.MjData(model)
        hand = self._task.hand
        joints = physics.bind([hand.mjcf_model.find("joint", j) for j in IK_JOINTS])
        self._ik_qpos = np.asarray(joints.qposadr)
        self._ik_dofs = np.asarray(joints.dofadr)
        self._ik_range = np.asarray(joints.range)
        site = physics.bind(hand.mjcf_model.find("site", "S_grasp"))
        self._palm = physics.bind(hand.mjcf_model.find("body", "palm")).element_id
        self._grasp_offset = np.asarray(model.site_pos[site.element_id]).copy()  # palm frame (the site's body)
        self._arm_base = physics.bind(hand.mjcf_model.find("body", "forearm")).xpos.copy()
        all_joints = physics.bind(hand.joints)
        self._hand_qpos = np.asarray(all_joints.qposadr)
        self._hand_dofs = np.asarray(all_joints.dofadr)
        actuators = physics.bind(hand.actuators)
        self._gain = np.asarray(actuators.gainprm)[:, 0]
        self._bias = np.asarray(actuators.biasprm)[:, :2]
        self._thumb_tip = physics.bind(hand.mjcf_model.find("site", "Tch_thtip")).element_id
        knuckles = physics.bind([hand.mjcf_model.find("joint", f + "J2") for f in FINGERS]).xanchor
        palm_rotation = physics.data.xmat[self._palm].reshape(3, 3)
        self._knuckles = palm_rotation.T @ (np.mean(knuckles, axis=0) - physics.data.xpos[self._palm])

    def ctrl_for_pose(self, physics, joint_targets: np.ndarray) -> np.ndarray:
        """Actuator inputs that hold the hand at ``joint_targets`` (30, joint order) against gravity.

        The Adroit's actuators are affine, force = gain * ctrl + b0 + b1 * q (the arm's b1/gain is -0.4,
        so its ctrl is not the joint target); at rest the actuator force balances gravity (``qfrc_bias``).
        """
        return self._ctrl_holding(physics.model.ptr, physics.data.qpos, joint_targets)

    def _ctrl_holding(self, model, qpos: np.ndarray, joint_targets: np.ndarray) -> np.ndarray:
        """``ctrl_for_pose`` in the state whose ``qpos`` is given (the object's pose from it)."""
        data = self._scratch
        data.qpos[:] = qpos
        data.qpos[self._hand_qpos] = joint_targets
        data.qvel[:] = 0.0
        mujoco.mj_forward(model, data)
        gravity = data.qfrc_bias[self._hand_dofs]
        return (gravity - self._bias[:, 0] - self._bias[:, 1] * joint_targets) / self._gain

    def solve_ik(
        self, physics, position: np.ndarray, rotation: np.ndarray, offset: np.ndarray | None = None,
        iterations: int = 60,
    ) -> tuple[np.ndarray, float]:
        """Arm and wrist joint targets placing the palm-frame point ``offset`` (m; default the grasp site
        ``S_grasp``) at ``position`` (world, m) with palm axes ``rotation``, from the current state, on a scratch
        copy; and the position error left (m)."""
        model, data = physics.model.ptr, self._scratch
        offset = self._grasp_offset if offset is None else offset
        data.qpos[:] = physics.data.qpos
        jacp = np.zeros((3, model.nv))
        jacr = np.zeros((3, model.nv))
        weight = 0.3  # metres per radian: trades orientation against position error
        for _ in range(iterations):
            mujoco.mj_kinematics(model, data)
            mujoco.mj_comPos(model, data)
            current = data.xmat[self._palm].reshape(3, 3)
            point = data.xpos[self._palm] + current @ offset
            position_error = position - point
            rotation_error = 0.5 * sum(np.cross(current[:, i], rotation[:, i]) for i in range(3))
            mujoco.mj_jac(model, data, jacp, jacr, point, self._palm)
            jac = np.vstack([jacp[:, self._ik_dofs], weight * jacr[:, self._ik_dofs]])
            error = np.concatenate([position_error, weight * rotation_error])
            step = jac.T @ np.linalg.solve(jac @ jac.T + 1e-3 * np.eye(6), error)
            data.qpos[self._ik_qpos] = np.clip(
                data.qpos[self._ik_qpos] + step, self._ik_range[:, 0], self._ik_range[:, 1]
            )
        mujoco.mj_kinematics(model, data)
        point = data.xpos[self._palm] + data.xmat[self._palm].reshape(3, 3) @ offset
        return data.qpos[self._ik_qpos].copy(), float(np.linalg.norm(position - point))

    def thumb_tip_offset(self, physics, grasp_type: GraspType) -> np.ndarray:
        """Palm-frame position (m) of the thumb tip closed in ``grasp_type`` (forward kinematics on the scratch
        copy)."""
        data = self._scratch
        data.qpos[:] = physics.data.qpos
        data.qpos[self._hand_qpos[len(IK_JOINTS):]] = self._hand_targets(grasp_type, 1.0, 1.0)
        mujoco.mj_kinematics(physics.model.ptr, data)
        rotation = data.xmat[self._palm].reshape(3, 3)
        return rotation.T @ (data.site_xpos[self._thumb_tip] - data.xpos[self._palm])

    def _plan(self, physics) -> None:
        """Choose the episode's plan: the candidates in the rules' order of preference, each tried on a copy of
        the state until one ends lifted (``trials`` at most); none lifting, the one lifted for the most steps, the
        rules' first on a tie. ``trials=0``: the rules' first plan, untried."""
        self.trials = []
        best, best_steps = None, -1
        for plan, targets in self._candidate_plans(physics):
            if self._params.trials == 0:
                best = (plan, targets)
                break
            trial = self.simulate(physics, plan, targets)
            self.trials.append(trial)
            if trial.lifted or trial.lifted_steps > best_steps:
                best, best_steps = (plan, targets), trial.lifted_steps
            if trial.lifted or len(self.trials) >= self._params.trials:
                break
        self.plan, self._targets = best

    def _candidate_plans(self, physics):
        """Plans (``GraspPlan``, keyframes), most preferred first, no two alike: the rules' own (the region's,
        or the body's when no heading near the region's wanted one is reachable); then with each grasp type,
        the region and then the body around the centre of mass at each wrap pitch (the pinch and the cup have
        one), the region with the wanted heading turned by each of ``trial_turns``, and the region lifted
        ``trial_lift_height`` only."""
        quantities = self._task.quantities
        asset = self._task.objects.active_asset
        top = float(quantities.object_pos[2] + asset.bounds[1, 2])
        region = quantities.aff_points
        rotation = np.zeros(9)
        mujoco.mju_quat2Mat(rotation, quantities.object_quat)
        body = body_points(
            asset, quantities.object_pos, rotation.reshape(3, 3), quantities.object_com,
            2.0 * self._params.half_hand_width,
        )
        seen = set()

        def new(candidate):
            plan, (_, joints) = candidate
            key = (plan.grasp_type, np.round(joints, 4).tobytes())
            if key in seen:
                return False
            seen.add(key)
            return True

        first = self.plan_region(physics, region, top)
        if first[0].axis is not None and not first[0].reachable:
            # No heading near the one the region wants is in the arm's reach (a handle pointing at the hand):
            # the body around the centre of mass instead.
            first = self.plan_region(physics, body, top)
        if new(first):
            yield first
        p = self._params
        variants = [{"pitches": pitches} for pitches in [None, *([pitch] for pitch in p.pitches)]]
        variants = [(points, variant) for points in (region, body) for variant in variants]
        variants += [(region, {"turn": turn}) for turn in p.trial_turns]
        variants += [(region, {"lift_height": p.trial_lift_height})]
        for points, variant in variants:
            for grasp_type in GraspType:
                if "pitches" in variant and variant["pitches"] is not None and grasp_type is not GraspType.WRAP:
                    continue  # the pinch and the cup have one pitch each
                candidate = self.plan_region(physics, points, top, grasp_type, **variant)
                if new(candidate):
                    yield candidate

    def simulate(self, physics, plan: GraspPlan, targets) -> Trial:
        """The rest of the episode under ``plan`` (and its keyframes ``targets``) simulated on a copy of the
        world's state, stepped as the world steps (the task's action-to-target map, the legacy substeps)."""
        model, trial, task = physics.model.ptr, self._trial_data, self._task
        mujoco.mj_copyData(trial, model, physics.data.ptr)
        ctrl_target = task.ctrl_target.copy()
        actuators = task.actuator_ids
        lifted, lifted_steps = False, 0
        for step in range(self._step_of(physics), task.config.episode_steps):
            ctrl = self._ctrl_holding(model, trial.qpos, self._joint_targets(plan, targets, step))
            ctrl_target = task.next_ctrl_target(ctrl_target, task.action_towards_ctrl(ctrl, ctrl_target))
            trial.ctrl[actuators] = ctrl_target
            legacy_substeps(model, trial, task.physics_steps_per_control_step)
            lifted = task.lifted_in(trial.sensordata)
            lifted_steps += lifted
        return Trial(plan, lifted, lifted_steps, trial.qpos.copy())

    def plan_region(
        self, physics, region: np.ndarray, top: float, grasp_type: GraspType | None = None,
        pitches: Sequence[float] | None = None, turn: float = 0.0, lift_height: float | None = None,
    ):
        """Grasp type, placement and the arm's keyframes (times as fractions of the episode, (K,); arm and
        wrist joint targets, (K, 8) rad) for the ``region``'s points
        (world, m) of an object ``top`` metres high: the first reachable placement over headings sorted by
        distance from the wanted one (at most ``heading_tolerance`` from it), at the type's first finger
        pitch, then at the next ones while the heading reached misses the wanted one by over ``turn_miss``.
        ``grasp_type`` and the wrap's ``pitches`` (rad) override the rules' choice; ``turn`` (rad) turns the
        wanted heading; ``lift_height`` (m) overrides the parameters'."""
        p = self._params
        quantities = self._task.quantities
        if grasp_type is None:
            grasp_type = choose_grasp_type(region_shape(region, top, p.axis_aspect), p)
        axis = grasp_axis(region, p.axis_aspect)
        point = grasp_point(region, axis, quantities.object_com, top, p)
        to_object = point[:2] - self._arm_base[:2]
        toward = float(np.arctan2(to_object[0], to_object[1])) + turn
        # The heading search's axis: the grasp axis turned by ``turn`` (the grasp point stays on the real one).
        cos, sin = np.cos(turn), np.sin(turn)
        heading_axis = None if axis is None else np.array(
            [cos * axis[0] + sin * axis[1], -sin * axis[0] + cos * axis[1]]
        )
        offset = self._palm_point(physics, grasp_type, region)
        # Finger pitches tried in turn at each heading.
        if grasp_type is GraspType.CUP:
            pitches = [p.cup_pitch]
        elif grasp_type is GraspType.PINCH:
            pitches = [p.pinch_pitch]
        elif pitches is None:
            pitches = list(p.pitches)
        headings = heading_candidates(heading_axis, toward, p.heading_step)
        headings = headings[heading_distance(headings, heading_axis, toward) <= p.heading_tolerance]
        best, best_miss = None, np.inf
        for pitch in pitches:
            found = self._first_reachable(physics, grasp_type, region, point, top, headings, pitch, offset)
            miss = float(heading_distance(np.array([found[0]]), heading_axis, toward)[0])
            reached, best_reached = found[-1] <= p.reach_tolerance, best is not None and best[-1] <= p.reach_tolerance
            if best is None or (reached and (not best_reached or miss < best_miss)):
                best, best_miss = found, miss
            # The next pitch (a tilted hand) only when this one misses the wanted heading by much.
            if best[-1] <= p.reach_tolerance and best_miss <= p.turn_miss:
                break
        heading, rotation, target, grasp, error = best
        start_joints = self.solve_ik(physics, target + p.hover_height * UP, rotation, offset)[0]
        lift_height = p.lift_height if lift_height is None else lift_height
        lifted = self.solve_ik(physics, target + lift_height * UP, rotation, offset)[0]
        keyframes = [(0.0, start_joints), (p.approach_end, start_joints), (p.descend_end, grasp), (p.lift_start, grasp), (p.lift_end, lifted)]
        times = np.array([time for time, _ in keyframes])
        targets = (times, np.stack([joints for _, joints in keyframes]))
        return GraspPlan(target, float(heading), axis, error <= p.reach_tolerance, grasp_type), targets

    def _first_reachable(self, physics, grasp_type, region, point, top, headings, pitch, offset):
        """The first of ``headings`` (rad) at which the hand with its fingers tilted ``pitch`` (rad) reaches its
        placement, else the one nearest to reaching it: (heading, rotation, target, joints, error (m))."""
        p = self._params
        found = None
        for heading in headings:
            rotation = hand_orientation(heading, pitch)
            target = self._placement(grasp_type, region, point, heading, top)
            joints, error = self.solve_ik(physics, target, rotation, offset)
            if found is None or error < found[-1] - p.reach_tolerance:
                found = (float(heading), rotation, target, joints, error)
            if error <= p.reach_tolerance:
                break
        return found

    def _palm_point(self, physics, grasp_type: GraspType, region: np.ndarray) -> np.ndarray:
        """The palm-frame point (m) that the type's placement puts at its target: the closed thumb's tip for
        the pinch, the point a region's radius below the knuckles and ``cup_ahead`` beyond them for the cup, else the grasp site."""
        if grasp_type is GraspType.PINCH:
            return self.thumb_tip_offset(physics, grasp_type)
        if grasp_type is GraspType.CUP:
            radius = 0.5 * region_shape(region, 0.0, self._params.axis_aspect).width
            return self._knuckles + np.array([0.0, -(radius + self._params.cup_gap), self._params.cup_ahead])
        return self._grasp_offset

    def _placement(self, grasp_type, region: np.ndarray, point: np.ndarray, heading: float, top: float):
        """Where (world, m) the type's palm-frame point goes for a grasp of the region at ``point`` with the
        fingers along ``heading`` (rad)."""
        p = self._params
        forward = np.array([np.sin(heading), np.cos(heading), 0.0])
        depth = np.abs((region - point) @ forward).max()
        if grasp_type is GraspType.WRAP:
            # The thumb closes behind the region, the fingers reach beyond it.
            return point - (p.back_offset + p.depth_offset * depth) * forward
        if grasp_type is GraspType.PINCH:
            # The closed thumb's tip goes to the region's near side (it closes during the descent, behind
            # the object), at the grasp height; the fingers close on the far side.
            target = point - (depth + p.pinch_clearance) * forward
            target[2] = max(p.pinch_height_fraction * top, p.pinch_min_height)
            return target
        if grasp_type is GraspType.CUP:
            # The knuckles over the centre of the round region: the fingers curl over its far side.
            radius = 0.5 * region_shape(region, 0.0, p.axis_aspect).width
            target = region.mean(axis=0)
            target[2] = region[:, 2].max() - radius
            return target
        return point.copy()

    def _hand_targets(self, grasp_type: GraspType, fingers: float, thumb: float) -> np.ndarray:
        """Finger and thumb joint targets (the 22 joints after the arm and wrist) of ``grasp_type``;
        ``fingers`` and ``thumb`` are how far each is closed, in [0, 1]."""
        p = self._params
        finger_pose = {GraspType.PINCH: p.pinch_fingers, GraspType.CUP: p.cup_fingers}.get(grasp_type, p.finger_close)
        thumb_pose = {GraspType.PINCH: p.pinch_thumb, GraspType.CUP: p.cup_thumb}.get(grasp_type, p.thumb_close)
        flexion = fingers * np.asarray(finger_pose)
        if grasp_type is GraspType.PINCH:
            # The fingers hook down with the thumb during the descent (tips beyond the far side), then squeeze.
            preshape = np.asarray(p.pinch_preshape)
            flexion = thumb * preshape + fingers * (np.asarray(finger_pose) - preshape)
        targets = dict.fromkeys(adroit_model.JOINTS[len(IK_JOINTS):], 0.0)
        for finger in FINGERS:
            for j, closed in zip(("J2", "J1", "J0"), flexion):
                targets[finger + j] = closed
        pose = np.asarray(p.thumb_open) + thumb * (np.asarray(thumb_pose) - np.asarray(p.thumb_open))
        targets.update(zip(THUMB_JOINTS, pose))
        return np.array([targets[j] for j in adroit_model.JOINTS[len(IK_JOINTS):]])

    def __call__(self, physics) -> np.ndarray:
        """The action in [-1, 1]^30 for the current state of the task's world. Under relative actions it steps
        the actuator targets along the straight line to the plan's (``GraspTask.action_towards_ctrl``): clipped
        actuator by actuator, the hand would leave the planned path and knock the object over."""
        step = self._step_of(physics)
        key = (id(physics), self._task.episode_yaw, self._task.objects.active_index)
        if self._episode_key != key or step == 0:
            if self._scratch is None:
                self._setup(physics)
            self._plan(physics)
            self._episode_key = key
        joint_targets = self._joint_targets(self.plan, self._targets, step)
        return self._task.action_towards_ctrl(self.ctrl_for_pose(physics, joint_targets))

    def _step_of(self, physics) -> int:
        return int(round(physics.data.time / self._task.control_timestep))

    def _joint_targets(self, plan: GraspPlan, targets, step: int) -> np.ndarray:
        """The hand's 30 joint targets (rad) at control ``step`` of an episode following ``plan``."""
        p = self._params
        t = step / self._task.config.episode_steps
        ramp = lambda start, end: float(np.clip((t - start) / (end - start), 0.0, 1.0))  # noqa: E731
        times, joints = targets
        arm = np.array([np.interp(t, times, joints[:, j]) for j in range(joints.shape[1])])
        fingers, thumb = ramp(p.fingers_start, p.fingers_end), ramp(p.thumb_start, p.thumb_end)
        hand = self._hand_targets(plan.grasp_type, fingers, thumb)
        return np.concatenate([arm, hand])


# ----- episodes ----------------------------------------------------------------------------------------------


@dataclasses.dataclass
class OracleEpisode:
    """One oracle episode: ``lifted`` at the final step, and how many steps the object was lifted."""

    object_name: str
    yaw: float
    lifted: bool
    lifted_steps: int
    final_height: float
    plan: GraspPlan


def run_episode(env, oracle: OraclePolicy, object_index: int, yaw: float) -> OracleEpisode:
    """Run one episode of the composer ``env`` with the oracle on object ``object_index`` at ``yaw`` (rad)."""
    env.task.select_next_episode(object_index, yaw)
    timestep = env.reset()
    lifted_steps = 0
    while not timestep.last():
        timestep = env.step(oracle(env.physics))
        lifted_steps += env.task.quantities.lifted
    q = env.task.quantities
    return OracleEpisode(q.object_name, yaw, q.lifted, lifted_steps, float(q.object_com[2]), oracle.plan)


def evaluate(env, oracle: OraclePolicy, yaws: int, names: Sequence[str] | None = None, report=print):
    """Per-object results over ``yaws`` evenly spaced yaws in [0, 180) degrees for each object of the world's set."""
    results: dict[str, list[OracleEpisode]] = {}
    for index, name in enumerate(env.task.objects.names):
        if names is not None and name not in names:
            continue
        runs = [run_episode(env, oracle, index, np.deg2rad(180.0 * k / yaws)) for k in range(yaws)]
        results[name] = runs
        report(
            f"{name:<12} lift {sum(r.lifted for r in runs):>2}/{yaws} ({100.0 * np.mean([r.lifted for r in runs]):5.1f}%)"
            f"  mean lifted steps {np.mean([r.lifted_steps for r in runs]):6.1f}"
            f"  per yaw: {' '.join('L' if r.lifted else ('l' if r.lifted_steps else '.') for r in runs)}"
        )
    return results


def summary_line(results: dict[str, list[OracleEpisode]]) -> str:
    lifted = sum(any(r.lifted for r in runs) for runs in results.values())
    n = len(results)
    return f"oracle lift success: {100.0 * lifted / n:.1f}% ({lifted}/{n} objects lifted at least once)"
