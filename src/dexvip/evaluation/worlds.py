"""The evaluation's worlds: an in-process env of the run's config and transforms, optionally under another noise
or with the object rescaled and reweighed, whose world time limit is extended for the stability test
(``GraspEnvironment.set_time_limit_steps``; the task keeps its episode length). The observation normaliser is
the run's, loaded and frozen, so evaluation leaves its statistics unchanged (training keeps one set of
statistics for all its worlds, so it fits the evaluation's batch of any size).
"""

from __future__ import annotations

import dataclasses
from typing import Any

import torch
from omegaconf import DictConfig, OmegaConf
from torchrl.envs import TransformedEnv, VecNormV2

from dexvip.envs.normalization import normaliser_prefix
from dexvip.evaluation.metrics import Protocol
from dexvip.training.checkpoint import CheckpointError


def observation_stats(transform_state: dict) -> dict | None:
    """The ``VecNormV2`` statistics in an env transform's ``state_dict`` (its extra-state layout: ``loc``, ``var``
    and ``count`` entries per key), or ``None`` if the run had no normaliser; raises if it
    has one that never saw an observation."""
    prefix = normaliser_prefix(transform_state)
    if prefix is not None:
        return transform_state[prefix + "_extra_state"]
    if any(key.endswith("._extra_state") and value == {} for key, value in transform_state.items()):
        raise CheckpointError("the checkpoint's observation normaliser has no statistics (no step was collected)")
    return None


def _container(node: Any) -> dict:
    """A plain dict of a config node, dataclass instance or mapping."""
    if dataclasses.is_dataclass(node):
        node = OmegaConf.structured(node)
    return OmegaConf.to_container(node, resolve=True) if OmegaConf.is_config(node) else dict(node)


def evaluation_world_config(cfg: DictConfig, noise: Any = None) -> DictConfig:
    """A copy of the run's config (resolved) with the evaluation's noise if given."""
    copy = OmegaConf.create(_container(cfg))
    if noise is not None:
        copy.noise = _container(noise)
    return copy


def with_objects(cfg: DictConfig, objects: Any) -> DictConfig:
    """A copy of the run's config with another ``objects`` config (``objects=<option>`` of
    ``python -m dexvip.evaluate``, as ``python -m dexvip.train`` takes it), to evaluate a policy on objects it
    never trained on."""
    copy = OmegaConf.create(_container(cfg))
    copy.objects = _container(objects)
    return copy


@dataclasses.dataclass(frozen=True)
class WorldSettings:
    """How to build the evaluation worlds: the run's config (a container), normaliser statistics, object
    scale and mass (None: the config's)."""

    cfg: dict
    observation_stats: dict | None
    object_scale: float = 1.0
    object_mass: float | None = None


def build_env(
    cfg: DictConfig,
    protocol: Protocol,
    worlds: int,
    seed: int,
    stats: dict | None,
    object_scale: float = 1.0,
    object_mass: float | None = None,
) -> TransformedEnv:
    """An in-process env of ``worlds`` worlds with the run's transforms, the normaliser loaded and frozen, a
    time limit of ``protocol.total_steps`` steps. ``stats``: the
    run's normaliser statistics (:func:`observation_stats`)."""
    from dexvip.envs.factory import make_base_env, make_env_transforms

    normalize = bool(cfg.collector.normalize_observations)
    if normalize and stats is None:
        raise CheckpointError("the run normalises observations but no normaliser statistics were given")
    base = make_base_env(cfg, worlds, seed, object_scale=object_scale, object_mass=object_mass)
    for world in base.composer_envs:
        world.set_time_limit_steps(protocol.total_steps)
    # Only the actor runs: no noise-free copies for a true-state critic, whatever the evaluation's noise.
    env = TransformedEnv(base, make_env_transforms(cfg, normalize, true_state=False))
    if normalize:
        vecnorm = next(t for t in env.transform if isinstance(t, VecNormV2))
        # Training keeps one set of statistics for all worlds (``reduce_batch_dims``): it fits any batch size.
        # Its entries are ``<statistic>.-|-.<key>``; those of the copies (``true_<key>``) are left out.
        state = {name: value.clone() for name, value in stats.items() if name.rsplit(".", 1)[-1] in vecnorm.in_keys}
        vecnorm.load_state_dict({"initialized": torch.tensor(True), "_extra_state": state})
        vecnorm.freeze()
    env.set_seed(seed)
    return env
