"""Build the grasping world from the Hydra config's groups (env, obs, objects): plain config nodes in,
composer objects out. Shared by training (through ``dexvip.envs``), the oracle and the demonstrations."""

from __future__ import annotations

import dataclasses
import functools
from collections.abc import Sequence

from dexvip.sim.arena import ContactSolver
from dexvip.sim.environment import make_composer_env
from dexvip.sim.hand import EgocentricCameraSpec, HandPhysics
from dexvip.sim.objects import load_object, object_set
from dexvip.sim.props import ObjectPhysics
from dexvip.sim.task import TaskConfig


def object_specs(objects_cfg) -> list[str]:
    """The objects of an ``objects`` config: set members, then names, ContactDB folders and mesh files."""
    specs: list[str] = []
    if objects_cfg.set:
        specs.extend(object_set(objects_cfg.set))
    specs.extend(objects_cfg.names)
    specs.extend(objects_cfg.contactdb_dirs)
    specs.extend(objects_cfg.mesh_files)
    if not specs:
        raise ValueError("objects: no object selected (set, names, contactdb_dirs and mesh_files are all empty)")
    return list(dict.fromkeys(specs))


@functools.lru_cache(maxsize=8)
def _load_assets(specs: tuple[str, ...], keep_frame: bool):
    return tuple(load_object(spec, keep_frame=keep_frame) for spec in specs)


def load_assets(objects_cfg, extra_scale: float = 1.0) -> tuple:
    """The ``ObjectAsset``s of an ``objects`` config (loaded once per process)."""
    assets = _load_assets(tuple(object_specs(objects_cfg)), bool(objects_cfg.get("keep_frame", False)))
    if extra_scale == 1.0:
        return assets
    # Uniform scaling about the object frame's origin keeps the object resting on z = 0.
    return tuple(
        dataclasses.replace(
            a, pieces=tuple(p * extra_scale for p in a.pieces), affordance_points=a.affordance_points * extra_scale
        )
        for a in assets
    )


def choice_name(value) -> str:
    """A config choice as a string: an enum member under the structured schema, a string in a bare node."""
    return getattr(value, "value", value)


def action_mode_name(env_cfg) -> str:
    """``env.action_mode`` as a string."""
    return choice_name(env_cfg.action_mode)


def task_config(env_cfg, obs_cfg) -> TaskConfig:
    return TaskConfig(
        episode_steps=env_cfg.episode_steps,
        control_timestep=env_cfg.control_timestep,
        physics_timestep=env_cfg.physics_timestep,
        yaw_range_deg=tuple(env_cfg.yaw_range_deg),
        object_position=tuple(env_cfg.object_position),
        drop_height=env_cfg.drop_height,
        touch_threshold=env_cfg.touch_threshold,
        initial_hand_pose=None if env_cfg.initial_hand_pose is None else tuple(env_cfg.initial_hand_pose),
        visual=obs_cfg.visual,
        image_size=obs_cfg.image_size,
        affordance_splat_radius=env_cfg.affordance_splat_radius,
        max_initial_penetration=env_cfg.max_initial_penetration,
        action_mode=action_mode_name(env_cfg),
        relative_action_step=env_cfg.relative_action_step,
    )


def make_world(env_cfg, obs_cfg, assets: Sequence, seed: int | None, object_mass: float | None = None,
               affordance_predictor=None):
    """The composer environment of the grasping task (``dexvip.sim``), no TorchRL; ``affordance_predictor``
    as ``GraspTask`` takes it (None: the objects' own affordance points)."""
    physics = env_cfg.physics
    friction = tuple(physics.friction)
    return make_composer_env(
        assets=assets,
        task_config=task_config(env_cfg, obs_cfg),
        hand_physics=HandPhysics(friction, physics.wrist_damping, physics.finger_damping),
        object_physics=ObjectPhysics(
            mass=physics.object_mass if object_mass is None else object_mass,
            friction=friction,
            rotational_damping=physics.object_rotational_damping,
            condim=physics.object_condim,
        ),
        camera=EgocentricCameraSpec(tuple(env_cfg.camera_pos), env_cfg.camera_pitch_deg, env_cfg.camera_fovy_deg),
        table_friction=friction,
        solver=ContactSolver(
            cone=choice_name(physics.cone),
            impratio=physics.impratio,
            noslip_iterations=physics.noslip_iterations,
        ),
        seed=seed,
        affordance_predictor=affordance_predictor,
    )
