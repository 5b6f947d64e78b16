"""Build the grasping world and its TorchRL environments from the Hydra config."""

from __future__ import annotations

import dataclasses
import functools
from collections.abc import Sequence

import torch
from torchrl.envs import Compose, ParallelEnv, RewardScaling, RewardSum, StepCounter, TransformedEnv, VecNormV2

from dexvip.envs.grasp_env import GraspEnv
from dexvip.envs.noise import make_noise_transforms
from dexvip.rewards import RewardFunction, make_reward_function
from dexvip.sim.environment import make_composer_env
from dexvip.sim.hand import EgocentricCameraSpec, HandPhysics
from dexvip.sim.objects import load_object, object_set
from dexvip.sim.props import ObjectPhysics
from dexvip.sim.task import TaskConfig

# Observations whose running mean and std the agent sees instead of raw values (m, rad, rad/s). Touch is
# already 0/1 and images are scaled in the model.
NORMALIZED_KEYS = ("joint_pos", "joint_vel", "hand_aff_dist")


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
def _load_assets(specs: tuple[str, ...]):
    return tuple(load_object(spec) for spec in specs)


def load_assets(objects_cfg, extra_scale: float = 1.0) -> tuple:
    """The ``ObjectAsset``s of an ``objects`` config (loaded once per process)."""
    assets = _load_assets(tuple(object_specs(objects_cfg)))
    if extra_scale == 1.0:
        return assets
    # Uniform scaling about the object frame's origin keeps the object resting on z = 0.
    return tuple(
        dataclasses.replace(
            a, pieces=tuple(p * extra_scale for p in a.pieces), affordance_points=a.affordance_points * extra_scale
        )
        for a in assets
    )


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
    )


def make_world(env_cfg, obs_cfg, assets: Sequence, seed: int | None, object_mass: float | None = None):
    """The composer environment of the grasping task (``dexvip.sim``), no TorchRL."""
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
        seed=seed,
    )


def make_reward(cfg) -> RewardFunction:
    target_pose = None
    if cfg.reward.pose:
        from dexvip.priors import load_priors

        target_pose = load_priors(cfg.priors.path).target_pose
    return make_reward_function(cfg.reward, target_pose)


def make_base_env(
    cfg, worlds: int, seed: int | None = None, object_scale: float = 1.0, object_mass: float | None = None
) -> GraspEnv:
    """One ``GraspEnv`` of ``worlds`` worlds (no transforms) in this process."""
    torch.set_num_threads(1)
    assets = load_assets(cfg.objects, object_scale)
    composer_envs = [make_world(cfg.env, cfg.obs, assets, None, object_mass) for _ in range(worlds)]
    env = GraspEnv(composer_envs, make_reward(cfg))
    if seed is not None:
        env.set_seed(seed)
    return env


def make_env(cfg, workers: int, worlds_per_worker: int, seed: int, normalize: bool) -> TransformedEnv:
    """The training/evaluation env: ``workers`` processes (1: this one) of ``worlds_per_worker`` worlds each,
    then the noise of ``cfg.noise`` (training and evaluation alike), observation normalisation, episode
    reward and length. Batch size ``[workers, worlds_per_worker]`` (``[worlds_per_worker]`` in process).

    Noise sits before normalisation, in the observations' own units. The normaliser's statistics are in
    the env's ``state_dict`` (saved with checkpoints, loaded by evaluation).
    """
    if workers > 1:
        base = ParallelEnv(
            workers,
            [functools.partial(make_base_env, cfg, worlds_per_worker, seed + i * worlds_per_worker) for i in range(workers)],
            mp_start_method="spawn",
        )
    else:
        base = make_base_env(cfg, worlds_per_worker, seed)
    env = TransformedEnv(base, make_env_transforms(cfg, normalize))
    env.set_seed(seed)
    return env


def make_env_transforms(cfg, normalize: bool) -> Compose:
    """The transforms ``make_env`` puts on its base env (noise, normalisation, episode reward and length), for
    envs built around ``make_base_env`` directly (evaluation: rescaled or reweighted objects, in process)."""
    transforms = list(make_noise_transforms(cfg.noise, obs=cfg.obs.name))
    if normalize:
        transforms.append(VecNormV2(in_keys=list(NORMALIZED_KEYS), decay=0.9999, eps=1e-4))
    # The episode reward is summed before scaling: logs and metrics read the reward as defined.
    transforms += [RewardSum(), StepCounter(), RewardScaling(loc=0.0, scale=cfg.agent.ppo.reward_scale)]
    return Compose(*transforms)
