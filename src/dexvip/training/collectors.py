"""The run's collection: TorchRL's collector of ``frames_per_batch`` frames over ``collector.workers`` envs, and
the learner's env beside it.

With one worker the training process steps the worlds itself, and a resumed run continues bit-exactly. With
several, or on Ray (``collector=ray``), each collector process (actor) steps its own env and a copy of the
policy; the training process keeps a one-world env that only holds the normaliser statistics (worker 0's,
fetched for checkpoints and the DAPG term).
"""

from __future__ import annotations

import copy
import functools
import logging
import signal

from omegaconf import DictConfig

from dexvip.agents.models import collection_policy
from dexvip.config import CollectorBackend
from dexvip.envs.factory import make_env
from dexvip.sim.world import choice_name
from dexvip.training.cluster import requeue_signal, under_scheduler
from dexvip.training.ray_collection import make_ray_collector, worker0_env_state
from dexvip.training.seeds import RESUMED_COLLECTORS_SEED_OFFSET, derived_seed
from dexvip.warning_filters import ignore_unavoidable_warnings

# At import: a spawned collector process imports this module (for its env factory) before TorchRL's collectors.
ignore_unavoidable_warnings()

log = logging.getLogger("dexvip.train")


def _collector_process_env(cfg: DictConfig, worlds: int, seed: int, normalize: bool, transform_state: dict | None):
    """``make_env`` in a collector process or Ray actor, which ignores Ctrl-C: the terminal sends SIGINT to every
    process of its group, and the training process handles it (fetches the workers' statistics, writes a
    checkpoint, then stops them). In a scheduler's job it also ignores SIGTERM and the requeue signal, which
    SLURM sends to every process of the job: the training process handles them, and stops its workers. (A Ray
    actor runs this in its main thread, and one thread of torch per reserved CPU: Ray sets OMP_NUM_THREADS.)"""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if under_scheduler():
        signal.signal(signal.SIGTERM, signal.SIG_IGN)
        signal.signal(requeue_signal(), signal.SIG_IGN)
    return make_env(cfg, worlds, seed, normalize, transform_state, cfg.collector.physics_threads)


def uses_ray(cfg: DictConfig) -> bool:
    """Whether the run's collector workers are Ray actors (``collector=ray``) rather than processes here."""
    return choice_name(cfg.collector.backend) == CollectorBackend.ray.value


def collects_in_process(cfg: DictConfig) -> bool:
    """Whether the training process steps the worlds itself: one worker, not on Ray."""
    return cfg.collector.workers == 1 and not uses_ray(cfg)


def make_learner_env(cfg: DictConfig):
    """The training process's env, seeded from the run's seed: the collector's ``worlds_per_worker`` worlds when
    ``collects_in_process``, else one world that holds the statistics the workers' envs share."""
    collector = cfg.collector
    in_process = collects_in_process(cfg)
    return make_env(
        cfg,
        collector.worlds_per_worker if in_process else 1,
        cfg.seed,
        collector.normalize_observations,
        physics_threads=collector.physics_threads if in_process else 1,
    )


def collector_env_factories(cfg: DictConfig, iteration: int, transform_state: dict | None = None) -> list:
    """The env factory of each collector process of a run starting at ``iteration`` (0: a new run): worker
    ``i``'s env of ``worlds_per_worker`` worlds, started from ``transform_state``, its worlds (and the process's
    torch stream, which samples actions and noise) seeded from ``s + i * worlds_per_worker``, ``s`` the run's
    seed for a new run. A resumed run's processes take ``s`` from (seed, iteration): seeded as at the run's start
    they would replay its first episodes, and two continuations of one checkpoint would share theirs."""
    worlds = cfg.collector.worlds_per_worker
    start = cfg.seed if iteration == 0 else derived_seed(cfg.seed, iteration, RESUMED_COLLECTORS_SEED_OFFSET)
    return [
        functools.partial(
            _collector_process_env, cfg, worlds, start + i * worlds, cfg.collector.normalize_observations, transform_state
        )
        for i in range(cfg.collector.workers)
    ]


def make_collector(cfg: DictConfig, policy_actor, frames: int, env=None, transform_state: dict | None = None,
                   iteration: int = 0):
    """TorchRL's collector of ``frames`` frames running ``policy_actor`` (on the CPU, where the envs are): over
    ``env`` in this process when ``collects_in_process``, else over ``collector.workers`` processes here or
    Ray actors (``collector=ray``), each with its own env (:func:`collector_env_factories`, for a run starting
    at ``iteration``) and a copy of the policy, which ``update_policy_weights_()`` refreshes."""
    from torchrl.collectors import Collector, MultiSyncCollector
    from torchrl.weight_update import SharedMemWeightSyncScheme

    common = dict(
        frames_per_batch=cfg.collector.frames_per_batch,
        total_frames=frames,
        reset_at_each_iter=True,
        device="cpu",
        # The policy is feed-forward: no InitTracker or other policy transforms to add.
        auto_register_policy_transforms=False,
    )
    policy = collection_policy(policy_actor)
    if collects_in_process(cfg):
        return Collector(env, policy, **common)
    factories = collector_env_factories(cfg, iteration, transform_state)
    if uses_ray(cfg):
        return make_ray_collector(cfg.collector, factories, policy, common)
    # Atomic weight sync: each worker keeps a private copy of the policy, refreshed by
    # ``update_policy_weights_()``, so a policy call never reads a mix of two weight versions.
    return MultiSyncCollector(
        factories, policy, weight_sync_schemes={"policy": SharedMemWeightSyncScheme(atomic=True)}, **common
    )


def fetch_worker_statistics(cfg: DictConfig, env, collector) -> None:
    """Copy worker 0's env state (normaliser statistics, the noise ramp's step count) into ``env``, the training
    process's, which checkpoints and the DAPG term read; each worker keeps its own, fed by the same distribution
    of worlds. Nothing to do when the training process steps the worlds itself."""
    if collects_in_process(cfg) or not env.transform.state_dict():
        return
    try:
        if uses_ray(cfg):
            env_state = worker0_env_state(collector)
        else:
            env_state = collector.state_dict()["worker0"]["env_state_dict"]
    except Exception as error:  # a worker stopped by the same Ctrl-C: keep the statistics last fetched
        log.warning("could not fetch the workers' normaliser statistics (%s): keeping the last ones", error)
        return
    # A TransformedEnv's state_dict is its transform's (same keys).
    env.transform.load_state_dict(copy.deepcopy(dict(env_state)))
