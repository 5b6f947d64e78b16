"""A scripted grasp: reach the affordance region, close the hand, lift.

It proves each object graspable in this world (``python -m dexvip.sim.oracle``) and will record the
demonstrations of the DAPG baseline, so it is a policy: ``OraclePolicy(task, params)(physics) -> action``.

How it works. At the first step of an episode it plans from the object's geometry only (world frame):
- the grasp axis is the main horizontal axis of the affordance points (a handle's length); affordance points
  spread about evenly in x and y (a round body) have none;
- the grasp point lies on the affordance region, slid along that axis towards the object's centre of mass (a
  hand holding a handle near the mass needs less grip against the object's turning), at the mean height of the
  affordance points there, capped so the palm stays above the object's top;
- the heading (finger direction) is across the grasp axis, or towards the object for a round region; the
  arm's reach in heading is limited (the arm's yaw joint pivots 0.7 m behind the hand, the lateral slide
  spans 0.5 m), so the heading nearest to the wanted one that inverse kinematics can reach is taken.
Damped least-squares inverse kinematics on the arm and wrist joints (MuJoCo Jacobians of the palm's grasp site
``S_grasp``, on a scratch copy of the state) gives joint targets for three placements of a palm facing down:
above the grasp point, at it, and lifted. The episode runs through phases (fractions of the episode):
approach above, descend, close the fingers then the thumb, lift, hold. Actions are the actuator inputs that
hold those joint targets against gravity, mapped to [-1, 1].

``python -m dexvip.sim.oracle`` runs it on an object set over evenly spaced yaws and prints per-object lift
rates (config ``conf/oracle.yaml``, Hydra overrides on the command line, e.g. ``objects=quick yaws=4``).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import mujoco
import numpy as np
from omegaconf import OmegaConf

from dexvip import config
from dexvip.sim import adroit_model

IK_JOINTS = adroit_model.ARM_JOINTS + ("WRJ1", "WRJ0")
FINGERS = ("FF", "MF", "RF", "LF")
THUMB_JOINTS = ("THJ4", "THJ3", "THJ2", "THJ1", "THJ0")


@dataclasses.dataclass
class OracleParams:
    """Phase ends as fractions of the episode; lengths in metres (world z, or along the grasp axis); headings
    in radians from world +y (the fingers' rest direction) towards +x; joint targets in radians."""

    approach_end: float = 0.25
    descend_end: float = 0.45
    fingers_end: float = 0.55
    # The thumb closes to its opposed pose during the descent, behind the object; the fingers close after.
    thumb_start: float = 0.25
    thumb_end: float = 0.45
    lift_start: float = 0.57
    lift_end: float = 0.75
    hover_height: float = 0.1
    grasp_height: float = 0.0
    # The grasp site goes this far behind the grasp point along the heading, plus ``depth_offset`` times the
    # region's half-depth along the heading: the thumb closes behind the object, the fingers reach beyond it.
    back_offset: float = 0.0
    depth_offset: float = 1.0
    lift_height: float = 0.15
    # The grasp site sits this far below the palm's surface: the grasp point is kept at least this far below
    # the object's top, so the palm can reach it without pushing the object down.
    palm_depth: float = 0.04
    # Affordance points whose horizontal spread along their main axis is under this multiple of the spread
    # across it are a round region, grasped from any side.
    axis_aspect: float = 1.8
    # Half the hand's width: the grasp point stays this far inside the ends of the region along its axis.
    half_hand_width: float = 0.04
    heading_step: float = 0.05
    reach_tolerance: float = 0.005
    # Closed finger joints: knuckle (J2), middle (J1) and tip (J0) flexion.
    finger_close: tuple[float, float, float] = (1.4, 1.4, 1.4)
    thumb_open: tuple[float, float, float, float, float] = (0.4, 0.2, 0.0, 0.0, 0.0)
    thumb_close: tuple[float, float, float, float, float] = (0.6, 1.2, 0.1, 0.4, -0.6)


@dataclasses.dataclass(frozen=True)
class GraspPlan:
    """Where the oracle grasps (world frame): grasp point (m), heading (rad), and whether it was reachable."""

    point: np.ndarray
    heading: float
    axis: np.ndarray | None
    reachable: bool


def hand_orientation(heading: float) -> np.ndarray:
    """Rotation (columns: palm x, y, z in world) of a palm facing down with fingers along ``heading``."""
    fingers = np.array([np.sin(heading), np.cos(heading), 0.0])
    back = np.array([0.0, 0.0, 1.0])  # palm +y is the back of the hand: palm facing down
    return np.stack([np.cross(back, fingers), back, fingers], axis=1)


def grasp_axis(aff_points: np.ndarray, aspect: float) -> np.ndarray | None:
    """Unit main horizontal axis of the affordance points (world x/y), or None for a round region."""
    xy = aff_points[:, :2] - aff_points[:, :2].mean(axis=0)
    _, spread, vt = np.linalg.svd(xy, full_matrices=False)
    if spread[0] < aspect * spread[1]:
        return None
    return vt[0]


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
        point = centre.copy()
        point[:2] = centre[:2] + s * axis
    point[2] = min(near[:, 2].mean() + params.grasp_height, top - params.palm_depth)
    return point


def heading_candidates(axis: np.ndarray | None, toward: float, step: float) -> np.ndarray:
    """Headings (rad, in (-pi, pi]) sorted by how far they are from the wanted one: across ``axis`` (either way),
    or ``toward`` (the direction from the arm to the object) for a round region."""
    headings = np.arange(-np.pi, np.pi, step)
    if axis is None:
        distance = np.abs(np.angle(np.exp(1j * (headings - toward))))
    else:
        across = np.arctan2(-axis[1], axis[0])  # heading of the direction perpendicular to the axis
        # Either way across grasps alike: angles are compared modulo pi.
        distance = np.abs(np.angle(np.exp(2j * (headings - across)))) / 2.0
    return headings[np.argsort(distance, kind="stable")]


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
        self._arm_base = physics.bind(hand.mjcf_model.find("body", "forearm")).xpos.copy()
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

    def solve_ik(
        self, physics, position: np.ndarray, rotation: np.ndarray, iterations: int = 60
    ) -> tuple[np.ndarray, float]:
        """Arm and wrist joint targets placing the grasp site at ``position`` (world, m) with palm axes
        ``rotation``, from the current state, on a scratch copy; and the position error left (m)."""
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
            data.qpos[self._ik_qpos] = np.clip(
                data.qpos[self._ik_qpos] + step, self._ik_range[:, 0], self._ik_range[:, 1]
            )
        mujoco.mj_kinematics(model, data)
        return data.qpos[self._ik_qpos].copy(), float(np.linalg.norm(position - data.site_xpos[self._site]))

    def _plan(self, physics) -> None:
        p = self._params
        quantities = self._task.quantities
        aff = quantities.aff_points
        axis = grasp_axis(aff, p.axis_aspect)
        top = float(quantities.object_pos[2] + self._task.objects.active_asset.bounds[1, 2])
        point = grasp_point(aff, axis, quantities.object_com, top, p)
        to_object = point[:2] - self._arm_base[:2]
        toward = float(np.arctan2(to_object[0], to_object[1]))
        best = None
        for heading in heading_candidates(axis, toward, p.heading_step):
            grasp, error = self.solve_ik(physics, point, hand_orientation(heading))
            if best is None or error < best[2] - p.reach_tolerance:
                best = (heading, grasp, error)
            if error <= p.reach_tolerance:
                break
        heading, grasp, error = best
        rotation = hand_orientation(heading)
        fingers = rotation[:, 2]
        depth = np.abs((aff - point) @ fingers).max()
        shift = p.back_offset + p.depth_offset * depth
        if shift:
            point = point - shift * fingers
            grasp, error = self.solve_ik(physics, point, rotation)
        up = np.array([0.0, 0.0, 1.0])
        self._targets = (
            self.solve_ik(physics, point + p.hover_height * up, rotation)[0],
            grasp,
            self.solve_ik(physics, point + p.lift_height * up, rotation)[0],
        )
        self.plan = GraspPlan(point=point, heading=float(heading), axis=axis, reachable=error <= p.reach_tolerance)

    def _hand_targets(self, fingers: float, thumb: float) -> np.ndarray:
        """Finger and thumb joint targets (the 22 joints after the arm and wrist); ``fingers`` and ``thumb``
        are how far each is closed, in [0, 1]."""
        p = self._params
        targets = dict.fromkeys(adroit_model.JOINTS[len(IK_JOINTS):], 0.0)
        for finger in FINGERS:
            for j, closed in zip(("J2", "J1", "J0"), p.finger_close):
                targets[finger + j] = fingers * closed
        pose = np.asarray(p.thumb_open) + thumb * (np.asarray(p.thumb_close) - np.asarray(p.thumb_open))
        targets.update(zip(THUMB_JOINTS, pose))
        return np.array([targets[j] for j in adroit_model.JOINTS[len(IK_JOINTS):]])

    def __call__(self, physics) -> np.ndarray:
        """The action in [-1, 1]^30 for the current state of the task's world."""
        step = int(round(physics.data.time / self._task.control_timestep))
        key = (id(physics), self._task.episode_yaw, self._task.objects.active_index)
        if self._episode_key != key or step == 0:
            if self._scratch is None:
                self._setup(physics)
            self._plan(physics)
            self._episode_key = key
        p = self._params
        t = step / self._task.config.episode_steps
        ramp = lambda start, end: float(np.clip((t - start) / (end - start), 0.0, 1.0))  # noqa: E731
        above, at, lifted = self._targets
        if t < p.descend_end:
            arm = above + ramp(p.approach_end, p.descend_end) * (at - above)
        else:
            arm = at + ramp(p.lift_start, p.lift_end) * (lifted - at)
        hand = self._hand_targets(ramp(p.descend_end, p.fingers_end), ramp(p.thumb_start, p.thumb_end))
        return self._task.action_from_ctrl(self.ctrl_for_pose(physics, np.concatenate([arm, hand])))


# ----- command line ------------------------------------------------------------------------------------------


@dataclasses.dataclass
class EpisodeResult:
    """One oracle episode: ``lifted`` at the final step, and how many steps the object was lifted."""

    object_name: str
    yaw: float
    lifted: bool
    lifted_steps: int
    final_height: float
    plan: GraspPlan


def run_episode(env, oracle: OraclePolicy, object_index: int, yaw: float) -> EpisodeResult:
    """Run one episode of the composer ``env`` with the oracle on object ``object_index`` at ``yaw`` (rad)."""
    env.task.select_next_episode(object_index, yaw)
    timestep = env.reset()
    lifted_steps = 0
    while not timestep.last():
        timestep = env.step(oracle(env.physics))
        lifted_steps += env.task.quantities.lifted
    q = env.task.quantities
    return EpisodeResult(q.object_name, yaw, q.lifted, lifted_steps, float(q.object_com[2]), oracle.plan)


def evaluate(env, oracle: OraclePolicy, yaws: int, names: Sequence[str] | None = None, report=print):
    """Per-object results over ``yaws`` evenly spaced yaws in [0, 180) degrees for each object of the world's set."""
    results: dict[str, list[EpisodeResult]] = {}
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


def summary_line(results: dict[str, list[EpisodeResult]]) -> str:
    lifted = sum(any(r.lifted for r in runs) for runs in results.values())
    n = len(results)
    return f"oracle lift success: {100.0 * lifted / n:.1f}% ({lifted}/{n} objects lifted at least once)"


@dataclasses.dataclass
class OracleRunConfig:
    """Schema of ``conf/oracle.yaml``: the world (env, obs, objects groups), the oracle's parameters, the
    number of evenly spaced yaws in [0, 180) degrees per object, and the world's seed."""

    env: config.EnvConfig = dataclasses.field(default_factory=config.EnvConfig)
    obs: config.ObsConfig = dataclasses.field(default_factory=config.ObsConfig)
    objects: config.ObjectsConfig = dataclasses.field(default_factory=config.ObjectsConfig)
    oracle: OracleParams = dataclasses.field(default_factory=OracleParams)
    yaws: int = 10
    seed: int = 0


def run(cfg) -> dict[str, list[EpisodeResult]]:
    """Evaluate the oracle on ``cfg.objects`` (an ``OracleRunConfig``) and print per-object rates, then the summary."""
    from dexvip.sim.world import load_assets, make_world

    fields = OmegaConf.to_container(cfg.oracle)
    params = OracleParams(**{k: tuple(v) if isinstance(v, list) else v for k, v in fields.items()})
    env = make_world(cfg.env, cfg.obs, load_assets(cfg.objects), seed=cfg.seed)
    results = evaluate(env, OraclePolicy(env.task, params), cfg.yaws)
    print(summary_line(results))
    return results


SCHEMAS = {"oracle_schema": OracleRunConfig}


def register_configs() -> None:
    """Register the schema of ``conf/oracle.yaml`` (``defaults: [oracle_schema, ...]``)."""
    from dexvip.cli import register_schemas

    register_schemas(SCHEMAS)


def main() -> None:
    from dexvip.cli import run_hydra

    run_hydra("oracle", run, SCHEMAS)


if __name__ == "__main__":
    main()
