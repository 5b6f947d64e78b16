"""The grasping task: the Adroit over a table, one object of a set, 200 control steps at 100 Hz.

The task exposes the per-step quantities that rewards and metrics read (``StepQuantities``): contact flags,
touch, hand points, affordance points, their distances, the object pose. It defines no reward: the TorchRL env
computes it from those quantities (the reward terms live in ``dexvip.rewards``).

Everything heavy is computed once per control step (``after_step``), never per physics substep; the
contact flags are counted by MuJoCo's contact sensors (hand = every geom of the hand's subtree, object =
the active object, table = its top and rim).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence

import numpy as np
from dm_control import composer
from dm_control.composer.observation import observable
from scipy.spatial.distance import cdist

from dexvip.errors import UserError
from dexvip.sim.arena import RIM_THICKNESS, TABLE_HALF_WIDTH, ContactSolver, TableArena
from dexvip.sim.hand import AdroitHand, EgocentricCameraSpec, HandPhysics
from dexvip.sim.objects.asset import NUM_AFFORDANCE_POINTS, farthest_point_sampling
from dexvip.sim.props import ObjectPhysics, ObjectSet
from dexvip.sim.vision import EgocentricVision

# Geom categories, to find the object's contacts with the table at reset.
_OTHER, _OBJECT, _TABLE = 0, 1, 2


ACTION_MODES = ("absolute", "relative")


def _contiguous(ids: np.ndarray) -> slice | np.ndarray:
    """``ids`` as a slice when they are consecutive (a view instead of a fancy-indexed copy), else as is."""
    ids = np.asarray(ids)
    if ids.size and np.array_equal(ids, np.arange(ids[0], ids[0] + ids.size)):
        return slice(int(ids[0]), int(ids[0]) + ids.size)
    return ids


def _unit_clip(action: np.ndarray) -> np.ndarray:
    """``action`` clipped to [-1, 1] by two ufuncs (``np.clip``'s Python dispatch costs more than the clip)."""
    return np.minimum(np.maximum(action, -1.0), 1.0)


class SimulationError(UserError):
    """The world cannot start an episode (e.g. an object intersecting or falling through the table)."""


@dataclasses.dataclass(frozen=True)
class TaskConfig:
    """Timing (s), episode length (control steps), object placement, observation switches and the action map.

    ``action_mode``: ``absolute`` (the paper's and DAPG's) maps an action in [-1, 1]^30 linearly onto each
    actuator's ctrlrange; ``relative`` moves each actuator's target by ``action * relative_action_step *
    (ctrlrange width)`` per control step, from the initial hand pose, clipped to the ctrlrange. Relative
    targets make a policy's Gaussian noise a random walk around the current pose instead of a jump across
    the whole range at every step, and a constant action a steady motion (close the fingers, raise the arm).
    """

    episode_steps: int
    control_timestep: float
    physics_timestep: float
    yaw_range_deg: tuple[float, float]
    object_position: tuple[float, float]
    drop_height: float
    touch_threshold: float
    initial_hand_pose: tuple[float, ...] | None
    visual: bool
    image_size: int
    affordance_splat_radius: int
    max_initial_penetration: float
    action_mode: str = "absolute"
    relative_action_step: float = 0.0

    def __post_init__(self):
        if self.action_mode not in ACTION_MODES:
            raise ValueError(f"env.action_mode={self.action_mode!r}: expected one of {ACTION_MODES}")
        if self.action_mode == "relative" and not 0.0 < self.relative_action_step <= 1.0:
            raise ValueError(
                f"env.relative_action_step={self.relative_action_step}: relative actions need a step in (0, 1]"
            )


@dataclasses.dataclass(slots=True)
class StepQuantities:
    """What the world tells rewards and metrics at one control step (world frame, metres)."""

    object_name: str
    grasped: bool  # hand–object contact and no object–table contact
    lifted: bool  # grasped, and no hand–table contact either
    hand_object_contact: bool
    object_table_contact: bool
    hand_table_contact: bool
    touch: np.ndarray  # (21,) bool
    touch_fraction: float
    hand_points: np.ndarray  # (10, 3)
    aff_points: np.ndarray  # (20, 3) world, m: the tracked affordance points (predicted ones under a predictor)
    hand_aff_dist: np.ndarray  # (10, 20) m, hand points to the tracked affordance points
    true_hand_aff_dist: np.ndarray  # (10, 20) m, to the object's own affordance points (the metrics')
    object_pos: np.ndarray  # (3,) object frame origin
    object_quat: np.ndarray  # (4,) w x y z
    object_com: np.ndarray  # (3,)
    object_lift: float  # height (m) of the centre of mass above where it was at the episode's start
    joint_pos: np.ndarray  # (30,)
    joint_vel: np.ndarray  # (30,)


def check_fits_on_table(asset, position: tuple[float, float]) -> None:
    """An object at ``position`` (world x/y, m) must stay inside the table's rim at every yaw; else a one-line
    error naming it (a mesh in millimetres, say, or a wrong ``scale``)."""
    reach = float(np.linalg.norm(np.concatenate(asset.pieces)[:, :2], axis=1).max())
    free = TABLE_HALF_WIDTH - RIM_THICKNESS - float(np.abs(position).max())
    if reach > free:
        raise SimulationError(
            f"object '{asset.name}' ({asset.source}) reaches {reach * 100:.1f} cm from its centre, more than the "
            f"{free * 100:.1f} cm from the table's centre to its rim: check its units or scale"
        )


class GraspTask(composer.Task):
    """Grasp and lift one object of a set with the Adroit (paper Sec. 3.1)."""

    def __init__(
        self,
        assets: Sequence,
        config: TaskConfig,
        hand_physics: HandPhysics,
        object_physics: ObjectPhysics,
        camera: EgocentricCameraSpec,
        table_friction: tuple[float, float, float],
        solver: ContactSolver,
        affordance_predictor: Callable[[np.ndarray, np.ndarray], np.ndarray] | None = None,
    ):
        """``affordance_predictor`` (visual worlds): maps the first frame's RGB (3, H, W) uint8 and depth
        (1, H, W) m to a binary affordance mask (H, W); the episode then tracks 20 points sampled from the
        mask's back-projection instead of the object's own affordance points (paper, Supp. F)."""
        self._config = config
        if affordance_predictor is not None and not config.visual:
            raise ValueError("an affordance predictor needs a visual world (its input is the egocentric frame)")
        self._affordance_predictor = affordance_predictor
        for asset in assets:
            check_fits_on_table(asset, config.object_position)
        self._arena = TableArena(table_friction=table_friction)
        self._hand = AdroitHand(physics=hand_physics, camera=camera)
        self._arena.attach(self._hand)
        self._arena.set_contact_solver(solver)
        self._objects = ObjectSet(assets=assets, physics=object_physics)
        self._arena.add_free_entity(self._objects)
        # MuJoCo counts the contacts of the three pairs in C as it detects them (contact sensors): the flags
        # cost one read of three numbers per step instead of a classification of the contact array.
        hand, table, objects = self._hand.root_body, self._arena.table_body, self._objects.body
        sensors = self._arena.mjcf_model.sensor
        self._contact_sensors = (
            sensors.add("contact", name="hand_object", subtree1=hand, subtree2=objects, data="found"),
            sensors.add("contact", name="object_table", subtree1=objects, body2=table, data="found"),
            sensors.add("contact", name="hand_table", subtree1=hand, body2=table, data="found"),
        )
        self.set_timesteps(control_timestep=config.control_timestep, physics_timestep=config.physics_timestep)
        self._quantities: StepQuantities | None = None
        self._object_index_override: int | None = None
        self._object_weights: np.ndarray | None = None
        self._yaw_override: float | None = None
        self._vision = (
            EgocentricVision(self._hand.egocentric_camera, config.image_size, config.affordance_splat_radius)
            if config.visual
            else None
        )
        self._build_observables()

    # ----- composer API -------------------------------------------------------------------------------
    @property
    def root_entity(self):
        return self._arena

    @property
    def arena(self) -> TableArena:
        return self._arena

    @property
    def hand(self) -> AdroitHand:
        return self._hand

    @property
    def objects(self) -> ObjectSet:
        return self._objects

    @property
    def config(self) -> TaskConfig:
        return self._config

    @property
    def task_observables(self):
        return self._task_observables

    def _build_observables(self):
        # Observables read the quantities computed once per control step in ``after_step``: composer
        # evaluates them after that hook, at the last substep only.
        quantity = lambda name: (lambda physics: getattr(self._quantities, name))  # noqa: E731
        obs = {
            "joint_pos": observable.Generic(quantity("joint_pos")),
            "joint_vel": observable.Generic(quantity("joint_vel")),
            "touch": observable.Generic(lambda physics: self._quantities.touch.astype(np.float64)),
            "hand_points": observable.Generic(quantity("hand_points")),
            "aff_points": observable.Generic(quantity("aff_points")),
            "hand_aff_dist": observable.Generic(lambda physics: self._quantities.hand_aff_dist.ravel()),
            "ctrl_target": observable.Generic(lambda physics: self._ctrl_target),
        }
        if self._vision is not None:
            obs["rgb"] = observable.Generic(lambda physics: self._vision.rgb)
            obs["depth"] = observable.Generic(lambda physics: self._vision.depth)
            obs["aff_map"] = observable.Generic(lambda physics: self._vision.affordance_map)
        for o in obs.values():
            o.enabled = True
        self._task_observables = obs

    def after_compile(self, physics, random_state):
        del random_state
        self._geom_category = np.full(physics.model.ngeom, _OTHER, dtype=np.int8)
        self._geom_category[physics.bind(self._arena.table_geoms).element_id] = _TABLE
        self._object_geom_ids = self._objects.all_geom_ids(physics)
        self._touch_adr = _contiguous(physics.bind(self._hand.touch_sensors).adr)
        self._contact_adr = _contiguous(physics.bind(self._contact_sensors).adr)
        self._hand_point_ids = np.asarray(physics.bind(self._hand.hand_point_sites).element_id)
        self._object_body_id = physics.bind(self._objects.body).element_id
        self._qpos_adr = _contiguous(physics.bind(self._hand.joints).qposadr)
        self._qvel_adr = _contiguous(physics.bind(self._hand.joints).dofadr)
        actuators = physics.bind(self._hand.actuators)
        ctrlrange = np.asarray(actuators.ctrlrange)
        self._ctrl_low, self._ctrl_high = ctrlrange[:, 0], ctrlrange[:, 1]
        self._ctrl_half_span = 0.5 * (self._ctrl_high - self._ctrl_low)
        self._relative_step = (
            self._config.relative_action_step * (self._ctrl_high - self._ctrl_low)
            if self._config.action_mode == "relative"
            else None
        )
        self._actuator_ids = _contiguous(actuators.element_id)
        self._take_data_views(physics)
        joint_range = np.asarray(physics.bind(self._hand.joints).range)
        if self._config.initial_hand_pose is None:
            self._initial_pose = np.clip(np.zeros(30), joint_range[:, 0], joint_range[:, 1])
        else:
            self._initial_pose = np.asarray(self._config.initial_hand_pose, dtype=np.float64)
        if self._vision is not None:
            self._vision.after_compile(physics)
        # The observation spec is read right after compilation, before any episode.
        self._geom_category[self._objects.geom_ids(physics)] = _OBJECT
        self._cache_active_object()
        self._episode_yaw = 0.0
        self._start_com_height = float(physics.data.xipos[self._object_body_id, 2])
        self._ctrl_target = self._initial_ctrl_target()
        self._update_quantities(physics)

    def action_spec(self, physics):
        from dm_env import specs

        return specs.BoundedArray((30,), np.float64, -np.ones(30), np.ones(30), name="action")

    def select_next_episode(self, object_index: int | None = None, yaw: float | None = None) -> None:
        """Fix the object (index into the set) and yaw (rad) of the next episode; ``None`` samples them."""
        self._object_index_override = object_index
        self._yaw_override = yaw

    def set_object_weights(self, weights: np.ndarray | None) -> None:
        """The probability of each object (index order) for sampled episodes; ``None``: uniform (one
        ``randint`` draw, so a run that never sets weights draws what it always did)."""
        if weights is not None:
            weights = np.asarray(weights, dtype=np.float64)
            if weights.shape != (len(self._objects.names),) or (weights < 0).any() or not np.isclose(weights.sum(), 1.0):
                raise ValueError(f"object weights must be {len(self._objects.names)} probabilities, got {weights}")
        self._object_weights = weights

    def initialize_episode(self, physics, random_state):
        n = len(self._objects.names)
        if self._object_index_override is not None:
            index = self._object_index_override
        elif self._object_weights is not None:
            index = int(random_state.choice(n, p=self._object_weights))
        else:
            index = random_state.randint(n)
        low, high = np.deg2rad(self._config.yaw_range_deg)
        yaw = self._yaw_override if self._yaw_override is not None else random_state.uniform(low, high)
        self._objects.activate(physics, index)
        self._geom_category[self._object_geom_ids] = _OTHER
        self._geom_category[self._objects.geom_ids(physics)] = _OBJECT
        self._cache_active_object()
        physics.data.qpos[self._qpos_adr] = self._initial_pose
        physics.data.qvel[self._qvel_adr] = 0.0
        self._ctrl_target = self._initial_ctrl_target()
        physics.data.ctrl[self._actuator_ids] = self._ctrl_target
        x, y = self._config.object_position
        quat = np.array([np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2)])
        self._objects.set_pose(physics, np.array([x, y, self._config.drop_height]), quat)
        self._episode_yaw = float(yaw)
        physics.forward()
        self._start_com_height = float(physics.data.xipos[self._object_body_id, 2])
        self._check_initial_state(physics)
        self._update_quantities(physics)
        if self._affordance_predictor is not None:
            self._aff_local = self._predicted_affordance_points(physics)
            self._update_quantities(physics, render=False)

    def _predicted_affordance_points(self, physics) -> np.ndarray:
        """20 points (object frame, m) farthest-point sampled from the back-projection of the predicted mask of
        the frame just rendered (the reset's) through its depth."""
        vision = self._vision
        mask = np.asarray(self._affordance_predictor(vision.rgb, vision.depth), bool)
        rows, cols = np.nonzero(mask)
        if not len(rows):
            raise ValueError("the affordance predictor returned an empty mask (it must mark at least one pixel)")
        world = vision.back_project(physics, rows, cols, vision.depth[0, rows, cols])
        local = (world - self._mj_object_xpos) @ self._mj_object_xmat
        # Fewer distinct points than 20 (a mask of few pixels) repeat; the tracked array keeps its shape.
        chosen = farthest_point_sampling(local, NUM_AFFORDANCE_POINTS)
        return local[np.resize(chosen, NUM_AFFORDANCE_POINTS)]

    def _check_initial_state(self, physics):
        contact = physics.data.contact
        ncon = physics.data.ncon
        if ncon:
            cats = self._geom_category[contact.geom[:ncon]]
            on_table = ((cats[:, 0] == _OBJECT) & (cats[:, 1] == _TABLE)) | (
                (cats[:, 0] == _TABLE) & (cats[:, 1] == _OBJECT)
            )
            deepest = contact.dist[:ncon][on_table].min(initial=0.0)
            if deepest < -self._config.max_initial_penetration:
                raise SimulationError(
                    f"object '{self._objects.active_asset.name}' ({self._objects.active_asset.source}) starts "
                    f"{-deepest * 1000:.1f} mm inside the table: its lowest point must rest on z = 0"
                )

    def before_step(self, physics, action, random_state):
        del random_state
        self._ctrl_target = self.next_ctrl_target(self._ctrl_target, action)
        self._mj_ctrl[self._actuator_ids] = self._ctrl_target

    def next_ctrl_target(self, current: np.ndarray, action: np.ndarray) -> np.ndarray:
        """The actuator targets (rad or m, actuator order) that ``action`` sets from the ``current`` ones."""
        if self._relative_step is None:
            return self.ctrl_from_action(action)
        step = _unit_clip(action) * self._relative_step
        return np.minimum(np.maximum(current + step, self._ctrl_low), self._ctrl_high)

    def _initial_ctrl_target(self) -> np.ndarray:
        return np.clip(self._initial_pose, self._ctrl_low, self._ctrl_high)

    def ctrl_targets(self, actions: np.ndarray) -> np.ndarray:
        """The actuator targets (rad or m), in actuator order, that ``actions`` (T, 30) set at successive
        control steps of an episode from its start, under ``action_mode``: to replay an episode's controls
        on bare MuJoCo (the speed benchmark's raw row)."""
        targets = np.empty((len(actions), len(self._ctrl_low)))
        target = self._initial_ctrl_target()
        for t, action in enumerate(actions):
            target = targets[t] = self.next_ctrl_target(target, action)
        return targets

    def after_step(self, physics, random_state):
        del random_state
        self._update_quantities(physics)
        self._check_above_table()

    def _check_above_table(self) -> None:
        """An object below the table top within the table's footprint fell through it: its collision pieces
        are broken, or the hand forced it through (a thrown object lands on the floor, outside the footprint).
        The TorchRL env ends such an episode as diverged; scripted users (oracle, demonstrations) stop."""
        x, y, z = self._quantities.object_com.tolist()
        if z < -0.05 and abs(x) < TABLE_HALF_WIDTH and abs(y) < TABLE_HALF_WIDTH:
            asset = self._objects.active_asset
            raise SimulationError(
                f"object '{asset.name}' ({asset.source}) fell through the table: check its collision pieces "
                "(or the hand pushed it through)"
            )

    def get_reward(self, physics):
        """0: the TorchRL env computes the reward from ``quantities`` (``dexvip.rewards``)."""
        del physics
        return 0.0

    # ----- quantities ---------------------------------------------------------------------------------
    @property
    def vision(self) -> EgocentricVision | None:
        """The egocentric camera's renderer (``obs.visual`` worlds), else None."""
        return self._vision

    @property
    def quantities(self) -> StepQuantities:
        return self._quantities

    @property
    def episode_yaw(self) -> float:
        """Yaw (rad) about world z of the current episode's object."""
        return self._episode_yaw

    @property
    def ctrl_target(self) -> np.ndarray:
        """The actuator targets (rad or m) in force this step."""
        return self._ctrl_target

    def ctrl_from_action(self, action: np.ndarray) -> np.ndarray:
        """Actuator targets (rad or m) for an action in [-1, 1]^30 under ``action_mode=absolute``."""
        return self._ctrl_low + (_unit_clip(action) + 1.0) * self._ctrl_half_span

    def action_towards_ctrl(self, ctrl: np.ndarray, current: np.ndarray | None = None) -> np.ndarray:
        """The action moving the actuator targets towards ``ctrl`` (rad or m, clipped to the actuators' ranges):
        ``action_from_ctrl`` under ``absolute``; under ``relative``, the longest step along the straight line to
        it (every actuator's step scaled alike), so the targets follow a path between poses, not each actuator
        its own clipped step. From the targets in force, or from ``current`` ones (a simulated trial's)."""
        if self._relative_step is None:
            return self.action_from_ctrl(ctrl)
        current = self._ctrl_target if current is None else current
        step = (np.clip(ctrl, self._ctrl_low, self._ctrl_high) - current) / self._relative_step
        peak = float(np.max(np.abs(step)))
        return step / peak if peak > 1.0 else step

    def action_from_ctrl(self, ctrl: np.ndarray) -> np.ndarray:
        """The action in [-1, 1]^30 that moves the actuator targets to ``ctrl`` (rad or m) at the next step:
        exactly under ``absolute``; under ``relative``, as far towards it as one step goes."""
        if self._relative_step is not None:
            return np.clip((ctrl - self._ctrl_target) / self._relative_step, -1.0, 1.0)
        return np.clip(2.0 * (ctrl - self._ctrl_low) / (self._ctrl_high - self._ctrl_low) - 1.0, -1.0, 1.0)

    def _take_data_views(self, physics) -> None:
        """Views into the compiled ``MjData`` of what every control step reads and writes, taken once: each
        attribute access on ``MjData`` builds a new array object, a dozen per step otherwise. The views stay
        valid as long as this compilation's ``MjData`` (``after_compile`` takes them anew)."""
        data = physics.data.ptr
        body = self._object_body_id
        self._mj_ctrl = data.ctrl
        self._mj_sensordata = data.sensordata
        self._mj_site_xpos = data.site_xpos
        self._mj_qpos, self._mj_qvel = data.qpos, data.qvel
        self._mj_object_xpos, self._mj_object_xquat = data.xpos[body], data.xquat[body]
        self._mj_object_xmat = data.xmat[body].reshape(3, 3)
        self._mj_object_com = data.xipos[body]

    def _cache_active_object(self) -> None:
        self._object_name = self._objects.active_asset.name
        self._true_aff_local = self._aff_local = self._objects.affordance_points_local()

    def contact_flags(self, sensordata: np.ndarray) -> tuple[bool, bool, bool, bool, bool]:
        """Hand–object, object–table and hand–table contact, then ``grasped`` and ``lifted`` (``StepQuantities``),
        read from an ``MjData.sensordata`` of this model (the world's, or a scratch copy's)."""
        hand_object, object_table, hand_table = (sensordata[self._contact_adr] > 0.0).tolist()
        grasped = hand_object and not object_table
        return hand_object, object_table, hand_table, grasped, grasped and not hand_table

    def lifted_in(self, sensordata: np.ndarray) -> bool:
        """``StepQuantities.lifted`` of the state whose ``sensordata`` is given."""
        return self.contact_flags(sensordata)[4]

    @property
    def actuator_ids(self) -> np.ndarray:
        """The hand's actuators' indices into ``MjData.ctrl``, in actuator order."""
        return self._actuator_ids

    def _update_quantities(self, physics, render: bool = True) -> None:
        """This step's ``StepQuantities`` and, in a visual world, its frame; ``render=False`` keeps the frame
        already rendered of this same state and redraws only the affordance map (new points, same view)."""
        hand_object, object_table, hand_table, grasped, lifted = self.contact_flags(self._mj_sensordata)
        touch = self._mj_sensordata[self._touch_adr] > self._config.touch_threshold
        xpos = self._mj_object_xpos.copy()
        aff_points = self._aff_local @ self._mj_object_xmat.T + xpos
        hand_points = self._mj_site_xpos[self._hand_point_ids]
        hand_aff_dist = cdist(hand_points, aff_points)
        com = self._mj_object_com.copy()
        self._quantities = StepQuantities(
            object_name=self._object_name,
            grasped=grasped,
            lifted=lifted,
            hand_object_contact=hand_object,
            object_table_contact=object_table,
            hand_table_contact=hand_table,
            touch=touch,
            touch_fraction=float(np.count_nonzero(touch)) / touch.size,
            hand_points=hand_points,
            aff_points=aff_points,
            hand_aff_dist=hand_aff_dist,
            true_hand_aff_dist=(
                hand_aff_dist if self._aff_local is self._true_aff_local
                else cdist(hand_points, self._true_aff_local @ self._mj_object_xmat.T + xpos)
            ),
            object_pos=xpos,
            object_quat=self._mj_object_xquat.copy(),
            object_com=com,
            object_lift=float(com[2]) - self._start_com_height,
            joint_pos=self._mj_qpos[self._qpos_adr].copy(),
            joint_vel=self._mj_qvel[self._qvel_adr].copy(),
        )
        if self._vision is not None:
            if render:
                self._vision.update(physics, aff_points)
            else:
                self._vision.splat(physics, aff_points)
