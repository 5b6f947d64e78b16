"""Collection on a Ray cluster (``collector=ray``, ``pip install -e ".[cluster]"``): one run across machines.

Each of ``collector.workers`` Ray actors owns an env of ``collector.worlds_per_worker`` worlds and a copy of
the policy, as a collector process does (TorchRL's ``RayCollector`` over single-env ``Collector`` actors); the
learner is the process where the run starts, which pushes the weights to the actors after each update. The
actors run wherever the cluster has ``collector.num_cpus`` free CPUs for each: ``collector.address`` names
the cluster (``<head>:6379``), null starts a local Ray on this machine for the run.

Every machine needs the same checkout of dexvip, installed in the same environment, at the same path (an
actor imports ``dexvip`` and reads its assets).
"""

from __future__ import annotations

import importlib.util
import logging
import math
import os
import socket

from dexvip.errors import UserError

log = logging.getLogger("dexvip.ray_collection")

GIB = 1024**3


class RayError(UserError):
    """Ray is missing, its cluster unreachable, or too small for the run's workers."""


def ray_installed() -> bool:
    """Whether Ray can be imported (``pip install -e ".[cluster]"``), without importing it (1-2 s)."""
    return importlib.util.find_spec("ray") is not None


def cpus_needed(collector) -> float:
    """The CPUs the run's actors reserve in the Ray cluster: ``collector.num_cpus`` for each worker."""
    return collector.workers * collector.num_cpus


def ray_init_config(collector) -> dict:
    """``ray.init``'s arguments for ``RayCollector``: none when this process is connected to a cluster already
    (``collector.address``: connected here, once per process, so a multirun's later jobs reuse the connection),
    else a local Ray sized to the run's workers, which the collector starts and stops with the run."""
    import ray

    if collector.address is not None and not ray.is_initialized():
        _connect(collector.address)
    if ray.is_initialized():
        _check_cpus(collector)
        return {}
    return {
        # A new Ray, not the last one `ray start` left on this machine (Ray's default, even once it has stopped).
        "address": "local",
        "num_cpus": math.ceil(cpus_needed(collector)),
        "include_dashboard": False,
        # The actors' own output (errors, warnings) on this process's stderr.
        "log_to_driver": True,
        "runtime_env": _actor_environment(),
    }


def _actor_environment() -> dict:
    """Ray's ``runtime_env`` of this run's actors: this process's OpenGL backend for MuJoCo's rendering."""
    return {"env_vars": {"MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}}


def _check_cpus(collector) -> None:
    """One line if the cluster has fewer CPUs than the workers reserve: the run would wait for its actors
    forever."""
    import ray

    available = ray.cluster_resources().get("CPU", 0)
    if available < cpus_needed(collector):
        where = f"at {collector.address}" if collector.address else "this process is connected to"
        raise RayError(
            f"collector.workers={collector.workers} x collector.num_cpus={collector.num_cpus} needs "
            f"{cpus_needed(collector):g} CPUs; the Ray cluster {where} has {available:g} (add machines with "
            "`ray start --address=<head>:6379`, or fewer workers)"
        )


def _check_reachable(address: str, timeout_s: float = 10.0) -> None:
    """One line if nothing answers at ``address`` (``host:port``) within ``timeout_s`` seconds: ``ray.init``
    would retry for minutes, logging its own warnings. ``auto`` and other forms are left to Ray."""
    host, _, port = address.rpartition(":")
    if not host or not port.isdigit():
        return
    try:
        socket.create_connection((host, int(port)), timeout=timeout_s).close()
    except OSError as error:
        raise RayError(f"collector.address={address}: no Ray cluster answers there ({error.strerror or error}); "
                       "start one with `ray start --head` on that machine") from None


def _connect(address: str) -> None:
    """Connect this process to the Ray cluster at ``address`` as a driver; one line if it cannot."""
    import ray

    _check_reachable(address)
    try:
        ray.init(address=address, log_to_driver=True, runtime_env=_actor_environment())
    except (ConnectionError, RuntimeError, ValueError) as error:
        reason = str(error).strip().splitlines()[0] if str(error).strip() else type(error).__name__
        raise RayError(f"collector.address={address}: cannot connect to a Ray cluster there ({reason})") from None
    log.info("Ray: connected to the cluster at %s (%g CPUs)", address, ray.cluster_resources().get("CPU", 0))


def remote_config(collector) -> dict:
    """``ray.remote``'s resources of each actor: ``collector.num_cpus`` CPUs, no GPU (the policy runs on the
    CPU in the collectors), and ``collector.memory_gb`` of memory if set (a scheduling reservation)."""
    config = {"num_cpus": collector.num_cpus, "num_gpus": 0}
    if collector.memory_gb is not None:
        config["memory"] = int(collector.memory_gb * GIB)
    return config


def _worker_class():
    """TorchRL's single-env ``Collector`` as a Ray actor class named in one line: Ray prefixes an actor's output
    with its ``repr``, which for a ``Collector`` spans the whole env and policy."""
    from torchrl.collectors import Collector

    class RayWorker(Collector):
        def __repr__(self) -> str:
            return f"worker {self.worker_idx}"

    return RayWorker


def make_ray_collector(collector, factories: list, policy, common: dict):
    """TorchRL's ``RayCollector`` of one ``Collector`` actor per env factory in ``factories`` (each with a copy
    of ``policy``), synchronous: a batch is every actor's ``frames_per_batch / workers`` frames, stacked
    ``[workers, worlds, T]`` as ``MultiSyncCollector``'s. ``common``: the collectors' keyword arguments."""
    from torchrl.collectors.distributed import RayCollector

    common = dict(common)
    actor_kwargs = {"auto_register_policy_transforms": common.pop("auto_register_policy_transforms")}
    return RayCollector(
        factories,
        policy,
        collector_class=_worker_class(),
        collector_kwargs=actor_kwargs,
        sync=True,
        ray_init_config=ray_init_config(collector),
        remote_configs=remote_config(collector),
        **common,
    )


def worker0_env_state(collector) -> dict:
    """Worker 0's env state (normaliser statistics, the noise ramp's step count): its actor's
    ``Collector.state_dict()["env_state_dict"]``, asked of that actor alone."""
    import ray

    return ray.get(collector.remote_collectors[0].state_dict.remote())["env_state_dict"]
