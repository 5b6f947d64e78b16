"""The grasped object as a composer entity that holds a whole object set and switches between them.

Switching objects must not recompile the MJCF at every reset. So one free body
carries every object of the set, each in a jointless child body of its own (rigidly attached, same frame);
at each episode one object is made active: its geoms collide and are drawn, every other object's child body
and geoms are disabled (``contype = conaffinity = 0``) and moved to a hidden geom group, and the free body's
mass and inertia are set to the active object's. The simulated degrees of freedom stay those of one rigid
object whatever the size of the set.

Why a child body per object: MuJoCo's broadphase bounds and filters bodies, and its midphase walks one
bounding-volume tree per body. With every object's pieces in one body, the body's box is the union of all
objects and its tree holds every piece, so inactive objects still cost collision time. A disabled child body
is skipped by the broadphase.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import mujoco
import numpy as np
import trimesh
from dm_control import composer, mjcf

VISIBLE_GROUP = 0
HIDDEN_GROUP = 3  # not drawn under dm_control's default scene options


@dataclasses.dataclass(frozen=True)
class ObjectPhysics:
    """Physical parameters of the object (Supp. Table E): mass (kg), friction (sliding, torsional, rolling),
    rotational damping of the free joint (N m s / rad), MuJoCo contact dimensionality."""

    mass: float
    friction: tuple[float, float, float]
    rotational_damping: float
    condim: int


@dataclasses.dataclass(frozen=True)
class _Inertia:
    mass: float
    com: np.ndarray  # (3,) object frame, m
    principal: np.ndarray  # (3,) kg m^2
    quat: np.ndarray  # (4,) w x y z, principal axes in the object frame


def _inertia_of(pieces: Sequence[np.ndarray], mass: float) -> _Inertia:
    """Mass properties of the union of convex pieces at uniform density, scaled to ``mass``.

    Overlapping pieces count twice; the error is small for pieces that touch at faces.
    """
    hulls = [trimesh.convex.convex_hull(np.asarray(p, dtype=np.float64)) for p in pieces]
    volumes = np.array([h.volume for h in hulls])
    total = volumes.sum()
    com = sum(v * h.center_mass for v, h in zip(volumes, hulls)) / total
    inertia = np.zeros((3, 3))
    for v, h in zip(volumes, hulls):
        piece_mass = mass * v / total
        # trimesh's moment_inertia is about the piece's own centre of mass at density 1.
        own = h.moment_inertia / h.volume * piece_mass
        offset = h.center_mass - com
        inertia += own + piece_mass * (np.dot(offset, offset) * np.eye(3) - np.outer(offset, offset))
    principal, axes = np.linalg.eigh(inertia)
    if np.linalg.det(axes) < 0:
        axes[:, 0] = -axes[:, 0]
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, axes.flatten())
    return _Inertia(mass=mass, com=com, principal=np.maximum(principal, 1e-7), quat=quat)


@dataclasses.dataclass(frozen=True)
class _CompiledIds:
    """MuJoCo ids of the set's elements in one compilation."""

    model: mujoco.MjModel  # the compilation they belong to
    geoms: list[np.ndarray]  # per object
    all_geoms: np.ndarray
    shape_bodies: np.ndarray  # per object
    body: int  # the free body


class ObjectSet(composer.Entity):
    """One rigid free body that can take the shape of any object of a set (see module docstring).

    ``assets`` are ``dexvip.sim.objects.ObjectAsset``-like: ``name``, ``pieces`` (convex vertex arrays, object
    frame, metres), ``affordance_points`` ((20, 3), object frame).
    """

    def _build(self, assets: Sequence, physics: ObjectPhysics, name: str = "object"):
        if not assets:
            raise ValueError("an object set needs at least one object")
        self._assets = tuple(assets)
        self._physics = physics
        self._mjcf_root = mjcf.RootElement(model=name)
        self._body = self._mjcf_root.worldbody.add("body", name="body")
        self._geoms: list[list[mjcf.Element]] = []
        self._shape_bodies: list[mjcf.Element] = []
        palette = np.array([[0.85, 0.3, 0.25], [0.25, 0.55, 0.85], [0.3, 0.7, 0.35], [0.85, 0.65, 0.2]])
        for k, asset in enumerate(self._assets):
            shape_body = self._body.add("body", name=f"object{k}")
            self._shape_bodies.append(shape_body)
            geoms = []
            for p, vertices in enumerate(asset.pieces):
                # Named by position in the set: two objects of one name (e.g. a library and a ContactDB mug) coexist.
                mesh = self._mjcf_root.asset.add(
                    "mesh", name=f"object{k}_{p}", vertex=np.asarray(vertices, dtype=np.float64).ravel()
                )
                geoms.append(
                    shape_body.add(
                        "geom", name=f"object{k}_{p}", type="mesh", mesh=mesh, friction=physics.friction,
                        condim=physics.condim, rgba=(*palette[k % len(palette)], 1.0),
                        # Every geom is compiled to collide (MuJoCo refuses to enable one that was not);
                        # ``activate`` disables all but one object's after compilation.
                        group=VISIBLE_GROUP if k == 0 else HIDDEN_GROUP,
                        # Mass comes from the explicit inertial below, switched per object at run time.
                        density=0,
                    )
                )
            self._geoms.append(geoms)
        self._inertias = tuple(_inertia_of(a.pieces, physics.mass) for a in self._assets)
        first = self._inertias[0]
        self._body.add(
            "inertial", pos=first.com, quat=first.quat, mass=first.mass, diaginertia=first.principal
        )
        self._affordance_points = tuple(np.asarray(a.affordance_points, dtype=np.float64) for a in self._assets)
        self._active = 0
        self._ids: _CompiledIds | None = None

    @property
    def mjcf_model(self):
        return self._mjcf_root

    @property
    def assets(self):
        return self._assets

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(a.name for a in self._assets)

    @property
    def body(self) -> mjcf.Element:
        return self._body

    @property
    def active_index(self) -> int:
        return self._active

    @property
    def active_asset(self):
        return self._assets[self._active]

    def affordance_points_local(self) -> np.ndarray:
        """The active object's 20 affordance points in its object frame (m)."""
        return self._affordance_points[self._active]

    def geom_ids(self, physics, index: int | None = None) -> np.ndarray:
        """MuJoCo geom ids of one object of the set (default: the active one), in ``physics``' compilation."""
        return self._compiled_ids(physics).geoms[self._active if index is None else index]

    def all_geom_ids(self, physics) -> np.ndarray:
        return self._compiled_ids(physics).all_geoms

    def _compiled_ids(self, physics) -> _CompiledIds:
        """The set's MuJoCo ids in ``physics``' compilation, looked up once per compilation (``bind`` per
        object at every reset cost more than the rest of the reset)."""
        if self._ids is None or self._ids.model is not physics.model.ptr:
            geoms = [np.asarray(physics.bind(g).element_id) for g in self._geoms]
            self._ids = _CompiledIds(
                model=physics.model.ptr,
                geoms=geoms,
                all_geoms=np.concatenate(geoms),
                shape_bodies=np.asarray(physics.bind(self._shape_bodies).element_id),
                body=int(physics.bind(self._body).element_id),
            )
        return self._ids

    def after_compile(self, physics, random_state):
        del random_state
        free_joint_dofs = physics.bind(self._free_joint()).dofadr + np.arange(3, 6)
        physics.model.dof_damping[free_joint_dofs] = self._physics.rotational_damping
        self.activate(physics, 0)

    def _free_joint(self):
        joints = mjcf.get_frame_freejoint(self._mjcf_root)
        if joints is None:
            raise RuntimeError("the object set must be attached with a free joint (arena.add_free_entity)")
        return joints

    def activate(self, physics, index: int) -> None:
        """Make object ``index`` of the set the simulated one (collisions, drawing, mass and inertia)."""
        if not 0 <= index < len(self._assets):
            raise IndexError(f"object index {index} outside the set of {len(self._assets)}")
        model, ids = physics.model, self._compiled_ids(physics)
        active = ids.geoms[index]
        for flags, off, on in (
            (model.geom_contype, 0, 1), (model.geom_conaffinity, 0, 1), (model.geom_group, HIDDEN_GROUP, VISIBLE_GROUP)
        ):
            flags[ids.all_geoms] = off
            flags[active] = on
        for flags in (model.body_contype, model.body_conaffinity):
            flags[ids.shape_bodies] = 0
            flags[ids.shape_bodies[index]] = 1
        inertia = self._inertias[index]
        model.body_mass[ids.body] = inertia.mass
        model.body_ipos[ids.body] = inertia.com
        model.body_iquat[ids.body] = inertia.quat
        model.body_inertia[ids.body] = inertia.principal
        # Constants derived from inertia (invweight0 for constraint softness, subtree masses) follow the object.
        mujoco.mj_setConst(model.ptr, physics.data.ptr)
        self._active = index

    def set_pose(self, physics, position: np.ndarray, quaternion: np.ndarray) -> None:
        """Place the object frame at ``position`` (world, m) with orientation ``quaternion`` (w, x, y, z), at rest."""
        joint = physics.bind(self._free_joint())
        joint.qpos = np.concatenate([position, quaternion])
        joint.qvel = np.zeros(6)
