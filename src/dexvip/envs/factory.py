"""Build the grasping world and its TorchRL environments from the Hydra config."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import torch
from torchrl.envs import Compose, RewardScaling, RewardSum, StepCounter, TransformedEnv

from dexvip.config import CriticInputs, EnvBackend
from dexvip.envs.grasp_env import GraspEnv
from dexvip.envs.noise import NOISED_KEYS, make_noise_transforms, true_state_copy, true_state_key
from dexvip.envs.normalization import HeldVecNorm
from dexvip.envs.object_sampling import make_object_sampler
from dexvip.envs.reward_schedule import LiftOnTableSwitch
from dexvip.errors import UserError
from dexvip.rewards import RewardFunction, make_reward_function
from dexvip.sim.objects.library import stands_for
from dexvip.sim.world import choice_name, load_assets, make_world

# Observations whose running mean and std the agent sees instead of raw values (m, rad, rad/s). Touch is
# already 0/1 and images are scaled in the model.
NORMALIZED_KEYS = ("joint_pos", "joint_vel", "hand_aff_dist", "ctrl_target", "aff_points")


def object_target_poses(priors) -> Callable[[str], np.ndarray]:
    """``name -> (30,)`` target pose of a world object from a priors file: a generated stand-in
    (``cup_standin``) takes the prior of the object it stands for."""
    return lambda name: priors.target_pose(stands_for(name))


def make_reward(cfg, object_names) -> RewardFunction:
    """The reward of ``cfg.reward``; with a pose term, the priors file must hold every object trained on
    (checked here, before any training time is spent)."""
    target_pose = None
    if cfg.reward.pose:
        from dexvip.priors import load_priors

        target_pose = object_target_poses(load_priors(cfg.priors.path))
        for name in object_names:
            target_pose(name)
    return make_reward_function(cfg.reward, target_pose)


def affordance_predictor(obs_cfg):
    """The world's affordance predictor under ``obs.affordance=predicted`` (the model of
    ``obs.affordance_model``), else None (the objects' own affordance points)."""
    if obs_cfg.affordance != "predicted":
        return None
    from dexvip.affordance.predictor import predictor_from_file
    from dexvip.paths import resolve_in_repo

    return predictor_from_file(resolve_in_repo(obs_cfg.affordance_model))


ENV_BACKENDS = tuple(backend.value for backend in EnvBackend)


def make_base_env(
    cfg,
    worlds: int,
    seed: int | None = None,
    object_scale: float = 1.0,
    object_mass: float | None = None,
    physics_threads: int = 1,
):
    """One env of ``worlds`` worlds (no transforms) in this process, of the simulator ``env.backend``: a
    ``GraspEnv`` (composer, its physics stepped on ``physics_threads`` threads) or an ``MJWarpGraspEnv``."""
    backend = choice_name(cfg.env.get("backend", "composer"))
    if backend not in ENV_BACKENDS:
        raise UserError(f"env.backend={backend}: expected one of {', '.join(ENV_BACKENDS)}")
    if backend == EnvBackend.mjwarp.value:
        return make_mjwarp_env(cfg, worlds, seed, object_scale, object_mass)
    torch.set_num_threads(1)
    assets = load_assets(cfg.objects, object_scale)
    predictor = affordance_predictor(cfg.obs)
    composer_envs = [make_world(cfg.env, cfg.obs, assets, None, object_mass, predictor) for _ in range(worlds)]
    env = GraspEnv(composer_envs, make_reward(cfg, [a.name for a in assets]), physics_threads=physics_threads)
    if seed is not None:
        env.set_seed(seed)
    return env


def make_mjwarp_env(cfg, worlds: int, seed: int | None = None, object_scale: float = 1.0,
                    object_mass: float | None = None):
    """One ``MJWarpGraspEnv`` of ``worlds`` worlds on ``env.mjwarp.device``: the composer world of ``cfg`` on
    MuJoCo Warp (``dexvip.sim.warp_world``)."""
    if cfg.env.physics.noslip_iterations != 0:
        raise UserError(f"env.physics.noslip_iterations={cfg.env.physics.noslip_iterations}: env.backend=mjwarp has "
                        "no noslip solver, set it to 0")
    if cfg.obs.visual:
        raise UserError(f"obs={cfg.obs.name}: env.backend=mjwarp has state observations only (obs=state)")
    try:
        from dexvip.envs.mjwarp_env import MJWarpGraspEnv
        from dexvip.sim.warp_world import WarpSizes
    except ImportError as error:
        raise UserError(f"env.backend=mjwarp needs MuJoCo Warp ({error.name} is missing): pip install -e '.[gpu]'") from None
    assets = load_assets(cfg.objects, object_scale)
    composer_env = make_world(cfg.env, cfg.obs, assets, None, object_mass)
    warp = cfg.env.mjwarp
    env = MJWarpGraspEnv(composer_env, worlds, make_reward(cfg, [a.name for a in assets]), warp.device,
                         WarpSizes(warp.contacts_per_world, warp.constraints_per_world))
    if seed is not None:
        env.set_seed(seed)
    return env


def make_env(
    cfg, worlds: int, seed: int, normalize: bool, transform_state: dict | None = None, physics_threads: int = 1
) -> TransformedEnv:
    """One process's training/evaluation env: ``worlds`` worlds stepped in this process, then the noise of
    ``cfg.noise`` (training and evaluation alike), observation normalisation, episode reward and length.
    Several collector processes each build one (``dexvip.train``).

    Noise sits before normalisation, in the observations' own units. The normaliser's statistics are in
    the env's ``transform.state_dict()`` (saved with checkpoints, loaded by evaluation); ``transform_state``
    starts them from such a state.
    """
    # The noise transforms draw from this process's torch RNG (a collector process starts unseeded).
    torch.manual_seed(seed)
    base = make_base_env(cfg, worlds, seed, physics_threads=physics_threads)
    env = TransformedEnv(
        base,
        make_env_transforms(cfg, normalize, training_frames_per_step=worlds * cfg.collector.workers,
                            training_objects=len(base.object_names)),
    )
    if transform_state is not None:
        env.transform.load_state_dict(transform_state)
    env.set_seed(seed)
    return env


def true_state_keys(cfg) -> list[str]:
    """The observations the env also delivers noise-free (``true_<key>``) when the critic reads the true state
    (``agent.model.critic_inputs=true_state`` or ``true_state_shared_encoder``): those the configured noise
    changes (none under ``noise=none`` or actuation noise alone, where the critic's inputs are the
    observations); none for the paper's critic."""
    if choice_name(cfg.agent.model.critic_inputs) == CriticInputs.observed.value:
        return []
    changed = {key for transform in make_noise_transforms(cfg.noise, obs=cfg.obs.name) for key in transform.out_keys}
    return [key for key in NOISED_KEYS if key in changed]


def make_env_transforms(
    cfg,
    normalize: bool,
    training_frames_per_step: int | None = None,
    true_state: bool = True,
    training_objects: int | None = None,
) -> Compose:
    """The transforms ``make_env`` puts on its base env (the object sampling of ``object_sampling``, noise-free
    copies for a true-state critic, noise, normalisation, episode reward and length, R_lift's pay on the table
    over training), for envs built around ``make_base_env`` directly (evaluation: rescaled or reweighted
    objects, in process). A training env passes ``training_frames_per_step`` (training frames per step of this
    env), which ``noise.ramp_frames``, ``reward.lift_on_table_from`` and
    ``collector.normalize_observations_until`` count in, and ``training_objects`` (its object count); without
    them there is no curriculum: the noise is full, R_lift is paid on the table as ``reward.lift_on_table``
    says, the statistics never hold and objects are drawn as the caller selects them. ``true_state=False``
    leaves out the noise-free copies (evaluation: only the actor runs)."""
    sampler = (make_object_sampler(cfg.object_sampling, training_objects, cfg.eval.success_window)
               if training_frames_per_step is not None and training_objects else None)
    transforms = [sampler] if sampler is not None else []
    copied = true_state_keys(cfg) if true_state else []
    transforms += [true_state_copy(copied)] if copied else []
    transforms += make_noise_transforms(cfg.noise, obs=cfg.obs.name, frames_per_step=training_frames_per_step,
                                        success_window=cfg.eval.success_window, objects=training_objects)
    if normalize:
        # One set of statistics for all worlds (averaged over the batch): each world sees the same
        # distribution, and the statistics then fit an env of any batch size (evaluation). A noise-free copy
        # has statistics of its own.
        keys = [*NORMALIZED_KEYS, *(true_state_key(k) for k in NORMALIZED_KEYS if k in copied)]
        until = cfg.collector.normalize_observations_until
        hold = (until, training_frames_per_step) if until is not None and training_frames_per_step is not None else None
        transforms.append(HeldVecNorm(in_keys=keys, decay=0.9999, eps=1e-4, reduce_batch_dims=True, hold_after=hold))
    # The episode reward is summed before scaling: logs and metrics read the reward as defined.
    transforms += [RewardSum(), StepCounter(), RewardScaling(loc=0.0, scale=cfg.agent.ppo.reward_scale)]
    # Last, so that the transforms before it keep their places in a checkpoint from a run without it.
    if cfg.reward.lift and cfg.reward.lift_on_table_from is not None and training_frames_per_step is not None:
        transforms.append(LiftOnTableSwitch(cfg.reward.lift_on_table_from, training_frames_per_step,
                                            cfg.reward.lift_on_table, fade_frames=cfg.reward.lift_on_table_fade))
    return Compose(*transforms)
