"""The grasping world on MuJoCo Warp: ``N`` worlds of one model stepped together on one device.

The world is defined once, by composer. ``WarpWorlds`` loads the compiled model of a ``GraspEnvironment``
(``dexvip.sim.environment``: the MJCF composer builds, compiled by composer, with the task's after-compile
settings such as the object's rotational damping) into MJWarp; there is no second model file. The control step
is composer's (``legacy_substeps``: ``step2``, the remaining substeps, ``step1``), the actuator targets come
from the task's own action map (``GraspTask.next_ctrl_target``) and the initial hand pose and actuator targets
are read from a reset of the composer world.

The object set. Composer keeps every object of the set in one free body, one jointless child body per object,
and switches the active one at reset in the model (``ObjectSet.activate``: collision flags, mass, inertia and
the constants ``mj_setConst`` derives from them). MJWarp shares one model between its worlds, but a model field
with a leading batch dimension can differ per world, so the same structure serves here, each world with its
own active object:
- collisions: every object's geoms are compiled to collide, and a world's parked objects have their mesh id
  set to -1 in its row of the batched ``geom_dataid``, which MJWarp's broadphase skips (a mesh absent from that
  world). Collision flags cannot differ per world in MJWarp; absent meshes are exactly "no collision".
- mass and inertia: every field the activation changes in the composer model (found by activating each object
  there once and comparing; ``body_inertia``, ``body_ipos``, ``body_iquat``, ``body_invweight0``,
  ``dof_invweight0``, ... as MuJoCo's own ``mj_setConst`` computed them) is batched per world, and a reset
  copies the chosen object's row into the world's.
The cost: those fields are stored once per world instead of once (a few hundred floats per world), the
broadphase still lists the parked objects' geom pairs and drops them by the mesh test, and kernels compiled
for the batched fields are specialised to them (one more compilation than an unbatched model).

Units: metres, radians, seconds; poses in the world frame; quaternions w x y z.
"""

from __future__ import annotations

import contextlib
import copy
import dataclasses
import math

import mujoco
import mujoco_warp as mjw
import numpy as np
import torch
import warp as wp
from dm_control import mjcf
from mujoco_warp._src import types as mjw_types
from mujoco_warp._src import warp_util

from dexvip.sim.arena import TABLE_HALF_WIDTH
from dexvip.sim.batch import BatchQuantities

# Model fields the activation changes that MJWarp cannot batch, and why that is fine: collision flags (the
# absent meshes of ``geom_dataid`` replace them) and the drawing group (nothing is drawn here).
_UNBATCHED_ACTIVATION_FIELDS = ("geom_contype", "geom_conaffinity", "body_contype", "body_conaffinity", "geom_group")
# MuJoCo's limit on accelerations and velocities (mjMAXVAL): beyond it MuJoCo warns (mjWARN_BADQACC) and
# composer ends the episode as diverged.
_MAX_VALUE = 1e10
# Below this height (m) within the table's footprint the object fell through the table (as ``GraspTask``'s check).
_FELL_THROUGH_HEIGHT = -0.05


@dataclasses.dataclass(frozen=True)
class WarpSizes:
    """MJWarp's memory per world: contacts and constraint rows (``mjw.make_data``'s ``nconmax``/``njmax``)."""

    contacts_per_world: int
    constraints_per_world: int


def _batched_model_fields() -> set[str]:
    return {f.name for f in dataclasses.fields(mjw_types.Model)
            if warp_util.is_array_spec(f.type) and getattr(f.type, "shape", ())[:1] == ("*",)}


def _unbatched_model_fields() -> set[str]:
    return {f.name for f in dataclasses.fields(mjw_types.Model) if warp_util.is_array_spec(f.type)} - _batched_model_fields()


def object_tables(composer_env) -> dict[str, np.ndarray]:
    """Per object of the set, the values of every batched MJWarp model field that ``ObjectSet.activate``
    changes, as composer's MuJoCo computes them: ``{field: (objects, *shape)}``; ``geom_dataid`` with the
    other objects' meshes absent (-1). Activates each object of ``composer_env`` in turn, then the first."""
    physics, objects = composer_env.physics, composer_env.task.objects
    model = physics.model.ptr
    fields = sorted(n for n in _batched_model_fields() if isinstance(getattr(model, n, None), np.ndarray))
    unbatched = sorted(n for n in dir(model) if not n.startswith("_") and isinstance(getattr(model, n), np.ndarray)
                       and n not in fields)
    snapshots, others = [], []
    for index in range(len(objects.names)):
        objects.activate(physics, index)
        snapshots.append({n: np.array(getattr(model, n)) for n in fields})
        others.append({n: np.array(getattr(model, n)) for n in unbatched})
    objects.activate(physics, 0)
    changed = {n for n in fields if any(not np.array_equal(snapshots[0][n], s[n]) for s in snapshots[1:])}
    mjw_unbatched = _unbatched_model_fields()
    stray = sorted(n for n in unbatched if n in mjw_unbatched and n not in _UNBATCHED_ACTIVATION_FIELDS
                   and any(not np.array_equal(others[0][n], o[n]) for o in others[1:]))
    if stray:
        raise RuntimeError(f"the object set's activation changes model fields MJWarp cannot batch per world: {stray}")
    tables = {n: np.stack([s[n] for s in snapshots]) for n in sorted(changed)}
    dataid = np.repeat(model.geom_dataid[None], len(objects.names), axis=0)
    for index in range(len(objects.names)):
        for other in range(len(objects.names)):
            if other != index:
                dataid[index, objects.geom_ids(physics, other)] = -1
    tables["geom_dataid"] = dataid
    return tables


class WarpWorlds:
    """``worlds`` copies of a composer ``GraspEnvironment``'s world on MJWarp ``device``, with their task
    quantities as torch tensors on that device (``quantities``)."""

    def __init__(self, composer_env, worlds: int, device: str, sizes: WarpSizes):
        task, physics = composer_env.task, composer_env.physics
        config = task.config
        self.task = task
        self.worlds = worlds
        self.device = wp.get_device(device)
        self.torch_device = wp.device_to_torch(self.device)
        self.object_names = tuple(task.objects.names)
        self.substeps = int(round(config.control_timestep / config.physics_timestep))
        self.episode_steps = config.episode_steps
        self._yaw_range = tuple(math.radians(v) for v in config.yaw_range_deg)
        self._object_origin = (*config.object_position, config.drop_height)
        self._touch_threshold = config.touch_threshold

        tables = object_tables(composer_env)
        # The reset state of the composer world: the initial hand pose and actuator targets (the task's own).
        composer_env.task.select_next_episode(0, 0.0)
        composer_env.reset()
        hand = task.hand
        bind = physics.bind
        self._hand_qpos = torch.as_tensor(np.array(bind(hand.joints).qposadr), device=self.torch_device)
        self._hand_dof = torch.as_tensor(np.array(bind(hand.joints).dofadr), device=self.torch_device)
        self._actuators = torch.as_tensor(np.array(bind(hand.actuators).element_id), device=self.torch_device)
        free_qpos = int(bind(mjcf.get_frame_freejoint(task.objects.mjcf_model)).qposadr)
        self._object_qpos = torch.arange(free_qpos, free_qpos + 7, device=self.torch_device)
        self._initial_pose = torch.as_tensor(np.array(bind(hand.joints).qpos), device=self.torch_device)
        self.initial_ctrl = np.array(bind(hand.actuators).ctrl)
        self._touch_adr = torch.as_tensor(np.array(bind(hand.touch_sensors).adr), device=self.torch_device)
        model = physics.model.ptr
        self._contact_adr = torch.as_tensor(
            [model.sensor_adr[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SENSOR, name)]
             for name in ("hand_object", "object_table", "hand_table")], device=self.torch_device)
        self._hand_points = torch.as_tensor(np.array(bind(hand.hand_point_sites).element_id), device=self.torch_device)
        self._body = int(bind(task.objects.body).element_id)
        self._affordance = torch.as_tensor(
            np.stack([np.asarray(a.affordance_points, dtype=np.float64) for a in task.objects.assets]),
            device=self.torch_device)

        mjm = copy.copy(model)
        # Every object's geoms collide in the model; a world's parked ones are absent through ``geom_dataid``.
        geoms = task.objects.all_geom_ids(physics)
        mjm.geom_contype[geoms] = 1
        mjm.geom_conaffinity[geoms] = 1
        shape_bodies = np.unique(mjm.geom_bodyid[geoms])
        mjm.body_contype[shape_bodies] = 1
        mjm.body_conaffinity[shape_bodies] = 1
        with wp.ScopedDevice(self.device):
            self.model = mjw.put_model(mjm, batch_sizes={name: worlds for name in tables})
            self.data = mjw.make_data(mjm, nworld=worlds, nconmax=sizes.contacts_per_world,
                                      njmax=sizes.constraints_per_world)
        self._tables = {name: torch.as_tensor(value, device=self.torch_device) for name, value in tables.items()}
        self._model_views = {name: wp.to_torch(getattr(self.model, name)) for name in tables}
        d = self.data
        self.qpos, self.qvel, self.ctrl = wp.to_torch(d.qpos), wp.to_torch(d.qvel), wp.to_torch(d.ctrl)
        self._qacc = wp.to_torch(d.qacc)
        self._sensordata = wp.to_torch(d.sensordata)
        # MJWarp's step1 clears all of sensordata, MuJoCo's only the sensors it recomputes: the touch sensors
        # (acceleration stage) composer reads after step1 are those of the last substep, kept here.
        self._acc_sensors = wp.zeros_like(d.sensordata)
        self._acc_sensordata = wp.to_torch(self._acc_sensors)
        self._site_xpos = wp.to_torch(d.site_xpos)
        self._xpos, self._xquat = wp.to_torch(d.xpos), wp.to_torch(d.xquat)
        self._xmat, self._xipos = wp.to_torch(d.xmat), wp.to_torch(d.xipos)
        self._overflow = wp.to_torch(d.overflow)
        self._reset_mask = wp.zeros(worlds, dtype=bool, device=self.device)
        self._reset_view = wp.to_torch(self._reset_mask)
        n, dev = worlds, self.torch_device
        self.object_index = torch.zeros(n, dtype=torch.int64, device=dev)
        self.episode_yaw = torch.zeros(n, dtype=torch.float64, device=dev)
        self.ctrl_target = np.repeat(self.initial_ctrl[None], n, axis=0)
        self._start_com_height = torch.zeros(n, dtype=self._xipos.dtype, device=dev)

    # ----- episodes ---------------------------------------------------------------------------------------------
    def reset(self, mask: torch.Tensor, objects: torch.Tensor, yaws: torch.Tensor) -> None:
        """Start new episodes in the worlds of ``mask`` ((N,) bool): object ``objects[mask]`` (index into the set)
        at yaw ``yaws[mask]`` (rad about world z). The other worlds keep their state."""
        mask = mask.to(self.torch_device)
        worlds = torch.nonzero(mask).reshape(-1)
        chosen = objects.to(self.torch_device)[worlds]
        for name, view in self._model_views.items():
            view[worlds] = self._tables[name][chosen].to(view.dtype)
        self._reset_view.copy_(mask)
        with self._launching():
            mjw.reset_data(self.model, self.data, reset=self._reset_mask)
        yaw = yaws.to(self.torch_device, torch.float64)[worlds]
        qpos = self.qpos
        qpos[worlds[:, None], self._hand_qpos] = self._initial_pose.to(qpos.dtype)
        pose = torch.zeros(len(worlds), 7, dtype=torch.float64, device=self.torch_device)
        pose[:, :3] = torch.tensor(self._object_origin, dtype=torch.float64)
        pose[:, 3], pose[:, 6] = torch.cos(yaw / 2), torch.sin(yaw / 2)
        qpos[worlds[:, None], self._object_qpos] = pose.to(qpos.dtype)
        self.ctrl[worlds[:, None], self._actuators] = torch.as_tensor(self.initial_ctrl, dtype=self.ctrl.dtype,
                                                                    device=self.torch_device)
        mask_np = mask.cpu().numpy()
        self.ctrl_target[mask_np] = self.initial_ctrl
        self.object_index[worlds] = chosen
        self.episode_yaw[worlds] = yaw
        # Every world's derived state anew from its own (unchanged in the others: functions of their state); the
        # others keep the touch readings of their last substep.
        with self._launching():
            mjw.forward(self.model, self.data)
        self._acc_sensordata[worlds] = self._sensordata[worlds]
        self._start_com_height[worlds] = self._xipos[worlds, self._body, 2]

    def step(self, actions: np.ndarray) -> None:
        """One control step of every world under ``actions`` ((N, 30) in [-1, 1]), mapped to actuator targets by
        the task's action map."""
        self.ctrl_target = self.task.next_ctrl_target(self.ctrl_target, np.asarray(actions, dtype=np.float64))
        self.ctrl[:, self._actuators] = torch.as_tensor(self.ctrl_target, dtype=self.ctrl.dtype, device=self.torch_device)
        with self._launching():
            self._physics_step()

    def _launching(self):
        """Where Warp launches its kernels: on a GPU, torch's current stream, so that they run in order with the
        torch operations on the same arrays (``wp.to_torch`` views) before and after."""
        if not self.device.is_cuda:
            return contextlib.nullcontext()
        return wp.ScopedStream(wp.stream_from_torch(torch.cuda.current_stream(self.torch_device)))

    def _physics_step(self) -> None:
        """``legacy_substeps`` on MJWarp: positions, contacts and sensors match the new state afterwards."""
        m, d = self.model, self.data
        mjw.step2(m, d)
        for _ in range(self.substeps - 1):
            mjw.step(m, d)
        wp.copy(self._acc_sensors, d.sensordata)
        mjw.step1(m, d)

    # ----- quantities -------------------------------------------------------------------------------------------
    def quantities(self) -> BatchQuantities:
        """Every world's ``StepQuantities`` of its current state (``GraspTask._update_quantities``'s)."""
        sensors = self._sensordata
        contacts = sensors[:, self._contact_adr] > 0.0
        hand_object, object_table, hand_table = contacts.unbind(dim=1)
        grasped = hand_object & ~object_table
        touch = self._acc_sensordata[:, self._touch_adr] > self._touch_threshold
        body = self._body
        xpos, xmat = self._xpos[:, body], self._xmat[:, body]
        aff_points = self._affordance[self.object_index].to(xpos.dtype) @ xmat.transpose(1, 2) + xpos[:, None]
        hand_points = self._site_xpos[:, self._hand_points]
        com = self._xipos[:, body]
        return BatchQuantities(
            object_names=self.object_names,
            object_index=self.object_index,
            grasped=grasped,
            lifted=grasped & ~hand_table,
            hand_object_contact=hand_object,
            object_table_contact=object_table,
            hand_table_contact=hand_table,
            touch=touch,
            touch_fraction=touch.sum(dim=1).to(xpos.dtype) / touch.shape[1],
            hand_points=hand_points,
            aff_points=aff_points,
            hand_aff_dist=torch.cdist(hand_points, aff_points),
            object_pos=xpos,
            object_quat=self._xquat[:, body],
            object_com=com,
            object_lift=com[:, 2] - self._start_com_height,
            joint_pos=self.qpos[:, self._hand_qpos],
            joint_vel=self.qvel[:, self._hand_dof],
        )

    def diverged(self, q: BatchQuantities) -> torch.Tensor:
        """(N,) bool: the worlds whose step composer would end as diverged: a state MuJoCo warns about (not
        finite, or beyond mjMAXVAL), a contact or constraint buffer overflow, or the object fallen through the
        table (``GraspTask``'s check)."""
        state = torch.cat([self.qpos, self.qvel, self._qacc], dim=1)
        bad = ~torch.isfinite(state).all(dim=1) | (state.abs() > _MAX_VALUE).any(dim=1)
        x, y, z = q.object_com.unbind(dim=1)
        fell = (z < _FELL_THROUGH_HEIGHT) & (x.abs() < TABLE_HALF_WIDTH) & (y.abs() < TABLE_HALF_WIDTH)
        return bad | (self._overflow != 0) | fell

    def sample_episodes(self, generator: torch.Generator, count: int, weights: torch.Tensor | None):
        """``count`` objects (uniform, or drawn with ``weights``) and yaws (uniform in ``env.yaw_range_deg``), as
        ``GraspTask.initialize_episode`` draws them, from torch's ``generator`` (CPU tensors)."""
        if weights is None:
            objects = torch.randint(len(self.object_names), (count,), generator=generator)
        else:
            objects = torch.multinomial(weights, count, replacement=True, generator=generator)
        low, high = self._yaw_range
        yaws = low + (high - low) * torch.rand(count, generator=generator, dtype=torch.float64)
        return objects, yaws
