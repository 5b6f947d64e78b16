"""Train a grasping policy with PPO: ``python -m dexvip.train [overrides]``.

Every component is a Hydra config group (``conf/``). The loop follows TorchRL's PPO recipe: a collector
gathers ``frames_per_batch`` frames from ``workers`` environment processes (or Ray actors, ``collector=ray``),
GAE computes advantages, and ``epochs`` passes of minibatch ``ClipPPOLoss`` update the actor-critic on
``device``; the collectors run a CPU copy of the actor, refreshed after each update.

Resume: the checkpoint holds the model, optimiser, normaliser statistics, frame and iteration counters and RNG
states. With one collector process (``collector.workers=1``) each iteration ``k`` starts from fresh episodes
(``reset_at_each_iter``) with the environments and torch reseeded from ``(seed, k)``, so a resumed run collects
the same next batch as an uninterrupted one. Collector processes are seeded once, when they start (from
``(seed, k)`` for a run resumed at ``k``): a resumed multi-process run continues with episodes of its own.
"""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")  # before mujoco is imported; worker processes inherit it

import copy
import functools
import json
import logging
import random
import signal
import time
from pathlib import Path

import numpy as np
import torch
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig, OmegaConf
from torchrl.envs import VecNormV2

from dexvip import paths
from dexvip.agents.bc import BehaviourCloningTerm, dapg_weight, pretrain
from dexvip.agents.models import collection_policy, make_actor_critic, motor_inputs
from dexvip.agents.ppo import lr_after_update, make_ppo_loss, ppo_update, scheduled_lr, transferred_weights
from dexvip.checkpoint import (
    RESUME_KEYS,
    CheckpointError,
    check_compatible,
    check_complete,
    keep_snapshot,
    load_checkpoint,
    mismatch_text,
    save_checkpoint,
)
from dexvip.cli import run_hydra
from dexvip.cluster import requeue_signal, start_resource_tracker_deaf_to_requeue, under_scheduler
from dexvip.config import CollectorBackend, CriticInputs, register_configs
from dexvip.demos import DemoError, cached_oracle_demos, load_demos, normalized
from dexvip.envs.factory import make_env, true_state_keys
from dexvip.envs.noise import true_state_key
from dexvip.envs.normalization import state_seeded_from, transferred_state
from dexvip.episodes import episode_stats, per_object_rates
from dexvip.errors import UserError
from dexvip.logs import MetricsLog
from dexvip.ray_collection import make_ray_collector, worker0_env_state
from dexvip.run_header import describe_run, log_run_header
from dexvip.seeds import RESUMED_COLLECTORS_SEED_OFFSET, derived_seed
from dexvip.sim.world import action_mode_name, choice_name, load_assets
from dexvip.validation import check_training_config
from dexvip.warning_filters import ignore_unavoidable_warnings

# At import: a spawned collector process imports this module (as __mp_main__) before TorchRL's collectors.
ignore_unavoidable_warnings()

log = logging.getLogger("dexvip.train")

CHECKPOINT_NAME = "checkpoints/last.pt"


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


class Trainer:
    """Owns the env, actor-critic, loss, optimiser and logs of one run directory."""

    def __init__(self, cfg: DictConfig, run_dir: Path):
        self.cfg = cfg
        self.run_dir = run_dir
        # The commit that writes the checkpoints: a later dexvip that cannot read their config names it.
        self.code_version = paths.code_version()
        self.checkpoint_path = run_dir / CHECKPOINT_NAME
        check_training_config(cfg)
        collector = cfg.collector
        state = self._load_resume_state() if cfg.resume else None
        torch.manual_seed(cfg.seed)
        # One worker: the worlds are stepped in this process and a resumed run continues bit-exactly.
        # Several, or on Ray: each collector process (actor) steps its own env and a copy of the policy; this
        # process keeps a one-world env that only holds the normaliser statistics (worker 0's, fetched for
        # checkpoints).
        in_process = collects_in_process(cfg)
        self.env = make_env(
            cfg,
            collector.worlds_per_worker if in_process else 1,
            cfg.seed,
            collector.normalize_observations,
            physics_threads=collector.physics_threads if in_process else 1,
        )
        true_keys = true_state_keys(cfg)
        critic_inputs = choice_name(cfg.agent.model.critic_inputs)
        shared = critic_inputs == CriticInputs.true_state_shared_encoder.value
        # The actor's encoder over observations no noise changes is the paper's critic.
        paper_critic = critic_inputs == CriticInputs.observed.value or (shared and not true_keys)
        critic_reads = None if paper_critic else {key: true_state_key(key) for key in true_keys}
        self.actor, self.critic = make_actor_critic(
            cfg.agent.model, cfg.obs.name, 30, cfg.obs.image_size, critic_reads, critic_shares_encoder=shared
        )
        if critic_inputs != CriticInputs.observed.value:
            log.info("critic: %s over the noise-free %s (agent.model.critic_inputs=%s; the paper's critic and "
                     "update: critic=paper)", "the actor's encoder" if shared else "its own encoder",
                     ", ".join(true_keys) or "observations (the noise changes none)", critic_inputs)
        self.loss, self.advantage = make_ppo_loss(self.actor, self.critic, cfg.agent.ppo)
        # The learner (actor, critic and the loss's copies of their parameters) on ``device``.
        self.device = torch.device(cfg.device)
        self.loss.to(self.device)
        self.optimizer = torch.optim.Adam(self.loss.parameters(), lr=cfg.agent.ppo.lr)
        self.frames = 0
        self.iteration = 0
        self.elapsed = 0.0
        self._resume_env_state = None
        if state is not None:
            self._restore(state)
            # A copy: VecNormV2 adopts the loaded tensors and updates them in place.
            self._resume_env_state = copy.deepcopy(state["env_transform"])
        elif cfg.init_from:
            self._start_from(Path(cfg.init_from))
        # What the collectors and the evaluation after training run: the actor on the CPU, where the envs
        # are, whatever the learner's device; ``_push_weights`` refreshes it after each update.
        self.collection_actor = copy.deepcopy(self.actor).to("cpu")
        method = cfg.method
        self.demos = self._load_demos() if method.bc_weight_initial > 0 or method.bc_pretrain_epochs > 0 else None
        self.bc_term = self._make_bc_term() if self.demos is not None and method.bc_weight_initial > 0 else None
        # Behaviour cloning comes first in a new run only (not a resumed one, nor one started from another's weights).
        self._pretrain_due = self.demos is not None and method.bc_pretrain_epochs > 0 and state is None and not cfg.init_from
        self.metrics = MetricsLog(run_dir, cfg.logger, run_name=run_dir.name)
        if cfg.resume:
            # A hard kill leaves the records logged after the last checkpoint, which this run logs again.
            self.metrics.drop_after(self.frames)
        self._stop_signal: int | None = None
        # In a submitit job, SIGTERM asks for a checkpoint and training goes on (see ``_on_signal``).
        self._checkpoint_asked = False
        self._last_checkpoint = self.frames
        self._requeue_signalled = False

    def _load_demos(self):
        """The demonstrations of ``method.demos`` (or the oracle's, recorded on first use), checked at start."""
        method = self.cfg.method
        assets = load_assets(self.cfg.objects)
        path = method.demos or cached_oracle_demos(self.cfg.env, assets, method.demos_per_object, report=log.info)
        demos = load_demos(path, assets, action_mode_name(self.cfg.env))
        missing = [key for key in motor_inputs(self.cfg.agent.model) if key not in demos.frames.keys()]
        if missing:
            raise DemoError(f"demonstrations {path} lack {missing}, which agent.model.motor_inputs reads")
        for target, source in demos.source_of.items():
            if target != source:
                log.info("demonstrations: none of %s, using those of %s", target, source)
        return demos

    def _normalised_demos(self, frames):
        vecnorm = next((t for t in self.env.transform if isinstance(t, VecNormV2)), None)
        return (normalized(frames, vecnorm) if vecnorm is not None else frames).to(self.device)

    def _make_bc_term(self) -> BehaviourCloningTerm:
        """DAPG's augmented term on the demonstrations, its weight ``λ0 · λ1^k · max A`` at the run's frames."""
        method = self.cfg.method
        size = self.cfg.collector.frames_per_batch // self.cfg.agent.ppo.minibatches

        def weight(max_advantage: float) -> float:
            return dapg_weight(method.bc_weight_initial, method.bc_weight_decay, self.frames,
                               method.dapg_iteration_frames, max_advantage)

        return BehaviourCloningTerm(
            self.actor, lambda: self._normalised_demos(self.demos.sample(size)), weight,
            standardized_advantage=bool(self.cfg.agent.ppo.normalize_advantage),
        )

    def _pretrain_bc(self) -> None:
        """DAPG's first phase (and all of method=bc): the observation statistics start from the demonstrations',
        then ``bc_pretrain_epochs`` epochs of behaviour cloning; the collectors start from both."""
        method = self.cfg.method
        vecnorm = next((t for t in self.env.transform if isinstance(t, VecNormV2)), None)
        if vecnorm is not None:
            if not vecnorm.initialized:
                self.env.reset()
            seeded = state_seeded_from(self.env.transform.state_dict(), self.demos.frames, vecnorm.decay)
            self.env.transform.load_state_dict(seeded)
            self._resume_env_state = copy.deepcopy(seeded)
        error = pretrain(
            self.actor, lambda size: [self._normalised_demos(f) for f in self.demos.epoch(size)],
            self.demos.frames["action"] if method.bc_std_from_demos else None, method.bc_pretrain_epochs,
            method.bc_pretrain_batch_size, method.bc_pretrain_lr,
        )
        std = (f"set to the demonstrations' (mean {float(self.demos.frames['action'].std(dim=0).mean()):.3f})"
               if method.bc_std_from_demos else "kept (method.bc_std_from_demos=false)")
        log.info("behaviour cloning: %d epochs over %d demonstration frames (batch %d, lr %g), mean action's "
                 "squared error %.4f -> %.4f; the action std %s", method.bc_pretrain_epochs, len(self.demos.frames),
                 method.bc_pretrain_batch_size, method.bc_pretrain_lr, error[0], error[-1], std)
        self.collection_actor.load_state_dict(self.actor.state_dict())
        self._pretrain_due = False

    @property
    def complete(self) -> bool:
        """Whether the run has done all it was set to: its frames, or for a run without reinforcement learning
        (method=bc) its behaviour cloning."""
        return self.frames >= self.cfg.collector.total_frames or not self.cfg.method.policy_gradient

    # ----- checkpoints --------------------------------------------------------------------------------
    def _load_resume_state(self) -> dict | None:
        """The checkpoint this run continues from. ``resume=true`` needs one: a run that was meant to continue does
        not start over unnoticed; ``resume=auto`` continues one if there is one, else starts a new run (a sweep
        job requeued before its first checkpoint, or started for the first time)."""
        if not self.checkpoint_path.exists():
            if self.cfg.resume != "auto":
                raise CheckpointError(
                    f"resume=true: no checkpoint to resume at {self.checkpoint_path} (resume=auto starts a new run "
                    "when there is none)"
                )
            log.info("resume=auto: no checkpoint at %s yet, starting a new run", self.checkpoint_path)
            return None
        state = load_checkpoint(self.checkpoint_path)
        check_compatible(state, self.cfg.obs.name, self.checkpoint_path)
        check_complete(state, RESUME_KEYS, self.checkpoint_path)
        return state

    def _restore(self, state: dict) -> None:
        try:
            self.loss.load_state_dict(state["loss"])
            self.optimizer.load_state_dict(state["optimizer"])
            # Checked now, applied again once the collector exists (see ``train``).
            self.env.transform.load_state_dict(state["env_transform"])
        except (RuntimeError, KeyError, ValueError) as error:
            raise CheckpointError(
                f"checkpoint {self.checkpoint_path} does not match this run's model or observations: "
                f"{mismatch_text(error)}"
            ) from None
        self.frames = int(state["frames"])
        self.iteration = int(state["iteration"])
        self.elapsed = float(state["elapsed"])
        torch.set_rng_state(state["rng"]["torch"])
        np.random.set_state(state["rng"]["numpy"])
        random.setstate(state["rng"]["python"])
        log.info("resumed from %s at %d frames (iteration %d)", self.checkpoint_path, self.frames, self.iteration)

    def _start_from(self, path: Path) -> None:
        """A new run from another run's checkpoint (``init_from``): its actor-critic, optimiser and observation
        statistics (``transferred_state``: the noise-free copies a true-state critic reads start from the
        observations' statistics of a run without them); frames, RNG and the noise ramp start anew."""
        try:
            state = load_checkpoint(path)
            check_compatible(state, self.cfg.obs.name, path)
            check_complete(state, ("loss", "optimizer", "env_transform", "frames", "config"), path)
        except CheckpointError as error:
            raise CheckpointError(f"init_from: {error}") from None
        try:
            self.loss.load_state_dict(transferred_weights(state["loss"], self.loss))
            self.optimizer.load_state_dict(state["optimizer"])
            env_state = transferred_state(state["env_transform"], self.env.transform)
            self.env.transform.load_state_dict(env_state)
        except (RuntimeError, KeyError, ValueError) as error:
            raise CheckpointError(
                f"init_from={path}: does not match this run's model or observations: {mismatch_text(error)}"
            ) from None
        # Applied again once the collector exists, and sent to every collector process, as for a resume.
        self._resume_env_state = copy.deepcopy(env_state)
        source = state["config"]
        log.info("init_from=%s: the weights, optimiser and observation statistics of a run of method=%s "
                 "noise=%s at %d frames; this run counts its frames from 0", path, source["method"]["name"],
                 source["noise"]["name"], state["frames"])

    def save(self) -> None:
        save_checkpoint(
            self.checkpoint_path,
            {
                "loss": self.loss.state_dict(),
                "optimizer": self.optimizer.state_dict(),
                "env_transform": self.env.transform.state_dict(),
                "frames": self.frames,
                "iteration": self.iteration,
                "elapsed": self.elapsed,
                "rng": {"torch": torch.get_rng_state(), "numpy": np.random.get_state(), "python": random.getstate()},
                "config": OmegaConf.to_container(self.cfg, resolve=True),
                "code_version": self.code_version,
            },
        )

    # ----- loop ---------------------------------------------------------------------------------------
    def _reseed(self) -> None:
        seed = derived_seed(self.cfg.seed, self.iteration)
        if self.in_process:
            self.env.set_seed(seed)
        torch.manual_seed(seed)

    @property
    def stop_signal(self) -> int | None:
        """The signal (SIGINT or SIGTERM) that stopped training early, if one did."""
        return self._stop_signal

    def _on_signal(self, signum, frame) -> None:
        """SIGINT, SIGTERM: checkpoint after this batch and stop. In a submitit job, SIGTERM only checkpoints:
        submitit ignores it, as it precedes the requeue signal on a preemption (or SLURM's own kill and
        requeue), and a job that exited on it would end unfinished, without a result, instead of requeued."""
        del frame
        if signum == signal.SIGTERM and under_scheduler():
            self._checkpoint_asked = True
        else:
            self._stop_signal = signum

    def _on_requeue(self, submitit_handler, signum, frame) -> None:
        """submitit's requeue signal: log, then its handler requeues the job and ends this process at once (a
        batch may take longer than the notice before the time limit). Nothing is saved mid-batch: the requeued
        job continues from the last checkpoint (and so does a later ``resume=true`` if submitit does not requeue,
        after too many time-outs)."""
        log.warning("signal %d: submitit requeues this job at %d frames; it continues from the checkpoint at %d "
                    "frames", signum, self.frames, self._last_checkpoint)
        self._requeue_signalled = True
        submitit_handler(signum, frame)

    @property
    def in_process(self) -> bool:
        return collects_in_process(self.cfg)

    def _make_collector(self, frames: int):
        return make_collector(
            self.cfg, self.collection_actor, frames, self.env if self.in_process else None, self._resume_env_state,
            self.iteration,
        )

    def _push_weights(self, collector) -> None:
        """The learner's weights into the collectors' policy: copied into the CPU actor (which the in-process
        collector runs), then sent to every worker's own copy (CPU tensors)."""
        self.collection_actor.load_state_dict(self.actor.state_dict())
        if not self.in_process:
            collector.update_policy_weights_()

    def _fetch_worker_statistics(self, collector) -> None:
        """Copy worker 0's env state (normaliser statistics, the noise ramp's step count) into this process's
        env, which checkpoints and the DAPG term read; each worker keeps its own, fed by the same distribution
        of worlds."""
        if self.in_process or not self.env.transform.state_dict():
            return
        try:
            if uses_ray(self.cfg):
                env_state = worker0_env_state(collector)
            else:
                env_state = collector.state_dict()["worker0"]["env_state_dict"]
        except Exception as error:  # a worker stopped by the same Ctrl-C: keep the statistics last fetched
            log.warning("could not fetch the workers' normaliser statistics (%s): keeping the last ones", error)
            return
        # A TransformedEnv's state_dict is its transform's (same keys).
        self.env.transform.load_state_dict(copy.deepcopy(dict(env_state)))

    def _set_lr(self, lr: float) -> None:
        for group in self.optimizer.param_groups:
            group["lr"] = lr

    def train(self) -> dict:
        from tqdm import tqdm

        cfg = self.cfg
        total = cfg.collector.total_frames
        if self._pretrain_due:
            self._pretrain_bc()
        if not cfg.method.policy_gradient:
            self.save()
            return self.summary([])
        remaining = total - self.frames
        if remaining <= 0:
            log.info("run already complete: %d frames of %d", self.frames, total)
            return self.summary([])
        previous = {s: signal.signal(s, self._on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
        if under_scheduler() and callable(submitit_handler := signal.getsignal(requeue_signal())):
            previous[requeue_signal()] = signal.signal(
                requeue_signal(), functools.partial(self._on_requeue, submitit_handler)
            )
        collector = self._make_collector(remaining)
        # ray.init (collector=ray) puts a SIGTERM handler of its own in place of this one.
        signal.signal(signal.SIGTERM, self._on_signal)
        if self._resume_env_state is not None and self.in_process:
            # Building the collector reset the env, which fed the normaliser one more observation than the
            # interrupted run had seen at this point: put its statistics back.
            self.env.transform.load_state_dict(copy.deepcopy(self._resume_env_state))
        # Before the first batch: the pre-trained weights, and Ray's weight sync set up.
        self._push_weights(collector)
        self._reseed()
        bar = tqdm(total=total, initial=self.frames, unit="frame", disable=not cfg.logger.progress_bar, dynamic_ncols=True)
        minibatch_size = cfg.collector.frames_per_batch // cfg.agent.ppo.minibatches
        history: list[dict] = []
        self._last_checkpoint = self.frames
        tick = time.perf_counter()
        try:
            for batch in collector:
                collect_seconds = time.perf_counter() - tick
                update_tick = time.perf_counter()
                if self.bc_term is not None:
                    self._fetch_worker_statistics(collector)  # the demonstrations are normalised as the batch is
                torch.set_num_threads(cfg.collector.update_threads)
                ppo = cfg.agent.ppo
                lr = scheduled_lr(ppo.lr, ppo.lr_schedule, self.frames, total, self.optimizer.param_groups[0]["lr"])
                self._set_lr(lr)
                losses = ppo_update(
                    self.loss, self.optimizer, batch.to(self.device), ppo.epochs, minibatch_size, ppo.max_grad_norm,
                    auxiliary=self.bc_term, advantage_per_epoch=ppo.advantage_per_epoch, max_kl=ppo.max_kl,
                )
                losses["lr"] = lr
                # Into the optimiser, so that a checkpoint keeps an adapted rate for the next update after a resume.
                self._set_lr(lr_after_update(ppo, lr, losses["kl_approx"]))
                if self.bc_term is not None:
                    losses.update(self.bc_term.pop_stats())
                self._push_weights(collector)
                torch.set_num_threads(1)  # the in-process env and the policy's forward pass: one thread each
                update_seconds = time.perf_counter() - update_tick
                self.frames += batch.numel()
                self.iteration += 1
                self.elapsed += collect_seconds + update_seconds
                record = self._record(batch, losses, collect_seconds, update_seconds)
                history.append(record)
                self.metrics.write(record)
                bar.update(batch.numel())
                bar.set_postfix(fps=f"{record['fps']:.0f}", success=f"{record['success_rate']:.2f}")
                # Saved inside the loop, never after it: an exhausted collector may reset its env once more,
                # which would put one observation too many into the saved normaliser statistics.
                finished = self.frames >= total or self._stop_signal is not None
                # At every multiple of the interval, so a resumed run checkpoints at the same frames.
                periodic = self.frames // cfg.checkpoint_interval > self._last_checkpoint // cfg.checkpoint_interval
                if finished or periodic or self._checkpoint_asked:
                    self._fetch_worker_statistics(collector)
                    self.save()
                    self._last_checkpoint = self.frames
                    if cfg.checkpoints_kept and (finished or periodic) and self._stop_signal is None:
                        keep_snapshot(self.checkpoint_path, self.frames, cfg.checkpoints_kept)
                    if self._checkpoint_asked and not finished:
                        log.warning("SIGTERM in a submitit job: checkpoint written at %d frames, training goes on "
                                    "(submitit requeues the job on its signal)", self.frames)
                    self._checkpoint_asked = False
                if self._stop_signal is not None:
                    log.warning("signal %d: checkpoint written at %d frames, exiting", self._stop_signal, self.frames)
                    break
                self._reseed()
                tick = time.perf_counter()
        # An error mid-run: keep what was learned. Not when submitit's requeue signal ends the process mid-batch
        # (a SystemExit, or its error when it does not requeue): that state would not continue as the run would
        # have gone on, so the last checkpoint stays.
        except Exception:
            if not self._requeue_signalled:
                self.save()
            raise
        finally:
            bar.close()
            collector.shutdown()
            for s, handler in previous.items():
                signal.signal(s, handler)
        return self.summary(history)

    def _record(self, batch, losses: dict, collect_seconds: float, update_seconds: float) -> dict:
        stats = episode_stats(batch, window=self.cfg.eval.success_window)
        n = len(stats)
        nxt = batch["next"]
        record = {
            "frames": self.frames,
            "iteration": self.iteration,
            "wall_seconds": self.elapsed,
            "fps": batch.numel() / (collect_seconds + update_seconds),
            "collect_fps": batch.numel() / collect_seconds,
            "episodes": n,
            "episode_reward": float(stats.reward.mean()) if n else float("nan"),
            "success_rate": float(stats.success.mean()) if n else 0.0,
            "lift_rate": float(stats.lifted.mean()) if n else 0.0,
            **per_object_rates(stats, self.env.base_env.object_names),
            "grasp_step_rate": float(nxt["grasped"].float().mean()),
            "touch_fraction": float(nxt["touch_fraction"].mean()),
            **({"noise_scale": float(nxt["noise_scale"].mean())} if "noise_scale" in nxt.keys() else {}),
            "diverged_episodes": int(stats.diverged.sum()),
            **losses,
        }
        for name, values in stats.terms.items():
            record[f"reward_{name}"] = float(values.mean()) if n else float("nan")
        return record

    def summary(self, history: list[dict]) -> dict:
        recent = history[-5:]
        mean = lambda key: float(np.mean([r[key] for r in recent])) if recent else float("nan")  # noqa: E731
        return {
            "frames": self.frames,
            "complete": self.complete,
            "wall_seconds": self.elapsed,
            "success_rate": mean("success_rate"),
            "lift_rate": mean("lift_rate"),
            "episode_reward": mean("episode_reward"),
            "fps": mean("fps"),
        }

    def close(self) -> None:
        self.metrics.close()
        if not self.env.is_closed:
            self.env.close()


def run(cfg: DictConfig) -> float:
    """One training run in Hydra's run (or sweep job) directory; returns the final success rate."""
    try:
        return _run(cfg)
    except UserError as error:
        raise SystemExit(f"error: {error}") from None


def _run(cfg: DictConfig) -> float:
    if under_scheduler():
        start_resource_tracker_deaf_to_requeue()
    hydra = HydraConfig.get()
    run_dir = Path(hydra.runtime.output_dir)
    run = describe_run(cfg, hydra.runtime.choices.get("experiment"), hydra.overrides.task)
    log_run_header(run)
    summary_path = run_dir / "summary.json"
    previous = json.loads(summary_path.read_text()) if summary_path.is_file() else {}
    finished = previous.get("complete", previous.get("frames", 0) >= cfg.collector.total_frames)
    if cfg.resume and finished and "evaluation" in previous:
        # A resumed sweep job that finished and was evaluated before: nothing to redo. Its summary is enough, so
        # a sweep restored from its archive (results/, without checkpoints) skips the job too.
        print(f"train summary: run already complete and evaluated ({summary_path})")
        return previous["success_rate"]
    trainer = Trainer(cfg, run_dir)
    try:
        summary = {"run": run, **trainer.train()}
        if cfg.eval.after_training and trainer.complete:
            from dexvip.evaluation.runs import evaluate_trainer

            summary["evaluation"] = evaluate_trainer(trainer, cfg.eval.after_training_episodes_per_object)
    finally:
        trainer.close()
    summary_path.write_text(json.dumps(summary, indent=2))
    log.info("summary: %s", summary)
    print(f"train summary: frames={summary['frames']} success_rate={summary['success_rate']:.3f} "
          f"lift_rate={summary['lift_rate']:.3f} fps={summary['fps']:.0f} run_dir={run_dir}")
    if trainer.stop_signal is not None:
        # The shell's status for a program ended by a signal: a multirun stops here too, its later jobs unstarted.
        print(f"interrupted by signal {trainer.stop_signal} at {trainer.frames} frames: checkpoint written, "
              f"resume=true continues it")
        raise SystemExit(128 + trainer.stop_signal)
    return summary["success_rate"]


def main() -> None:
    register_configs()
    # ``run`` by its importable name, not as ``__main__.run`` (``python -m dexvip.train``): a submitit job
    # unpickles its task by reference then, importing this module and its warning filters, instead of a copy
    # of ``__main__``'s functions and classes pickled by value.
    from dexvip.train import run as task

    run_hydra("config", task)


if __name__ == "__main__":
    main()
