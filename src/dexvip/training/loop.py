"""The training loop, TorchRL's PPO recipe: a collector gathers ``frames_per_batch`` frames from ``workers``
environment processes (or Ray actors, ``collector=ray``), GAE computes advantages, and ``epochs`` passes of
minibatch ``ClipPPOLoss`` update the actor-critic on ``device``; the collectors run a CPU copy of the actor,
refreshed after each update. Resume: :mod:`dexvip.training.resume`."""

from __future__ import annotations

import copy
import logging
import time
from pathlib import Path

import torch
from omegaconf import DictConfig

from dexvip import paths
from dexvip.agents.models import make_actor_critic
from dexvip.agents.ppo import lr_after_update, make_ppo_loss, ppo_update, scheduled_lr
from dexvip.config import CriticInputs
from dexvip.envs.factory import true_state_keys
from dexvip.envs.noise import true_state_key
from dexvip.sim.world import choice_name
from dexvip.training.checkpoint import keep_snapshot, save_checkpoint
from dexvip.training.cluster import StopSignals
from dexvip.training.collectors import collects_in_process, fetch_worker_statistics, make_collector, make_learner_env
from dexvip.training.pretraining import BehaviourCloning, uses_demonstrations
from dexvip.training.records import MetricsLog, iteration_record, run_summary
from dexvip.training.resume import CHECKPOINT_NAME, checkpoint_state, load_resume_state, restore, start_from
from dexvip.training.seeds import derived_seed
from dexvip.validation import check_training_config

log = logging.getLogger("dexvip.train")


def make_learner(cfg: DictConfig):
    """The actor and critic of ``agent.model`` (the critic reading the noise-free observations or the actor's
    encoder's, as ``agent.model.critic_inputs`` says)."""
    true_keys = true_state_keys(cfg)
    critic_inputs = choice_name(cfg.agent.model.critic_inputs)
    shared = critic_inputs == CriticInputs.true_state_shared_encoder.value
    # The actor's encoder over observations no noise changes is the paper's critic.
    paper_critic = critic_inputs == CriticInputs.observed.value or (shared and not true_keys)
    critic_reads = None if paper_critic else {key: true_state_key(key) for key in true_keys}
    actor, critic = make_actor_critic(
        cfg.agent.model, cfg.obs.name, 30, cfg.obs.image_size, critic_reads, critic_shares_encoder=shared
    )
    if critic_inputs != CriticInputs.observed.value:
        log.info("critic: %s over the noise-free %s (agent.model.critic_inputs=%s; the paper's critic and "
                 "update: critic=paper)", "the actor's encoder" if shared else "its own encoder",
                 ", ".join(true_keys) or "observations (the noise changes none)", critic_inputs)
    return actor, critic


class Trainer:
    """Owns the env, actor-critic, loss, optimiser and logs of one run directory."""

    def __init__(self, cfg: DictConfig, run_dir: Path):
        self.cfg = cfg
        self.run_dir = run_dir
        # The commit that writes the checkpoints: a later dexvip that cannot read their config names it.
        self.code_version = paths.code_version()
        self.checkpoint_path = run_dir / CHECKPOINT_NAME
        check_training_config(cfg)
        state = load_resume_state(cfg, self.checkpoint_path) if cfg.resume else None
        torch.manual_seed(cfg.seed)
        self.in_process = collects_in_process(cfg)
        self.env = make_learner_env(cfg)
        self.actor, self.critic = make_learner(cfg)
        self.loss, self.advantage = make_ppo_loss(self.actor, self.critic, cfg.agent.ppo)
        # The learner (actor, critic and the loss's copies of their parameters) on ``device``.
        self.device = torch.device(cfg.device)
        self.loss.to(self.device)
        self.optimizer = torch.optim.Adam(self.loss.parameters(), lr=cfg.agent.ppo.lr)
        self.frames = 0
        self.iteration = 0
        self.elapsed = 0.0
        # What the collectors' envs start from, when not from scratch.
        self._resume_env_state = None
        if state is not None:
            self.frames, self.iteration, self.elapsed = restore(
                state, self.loss, self.optimizer, self.env, self.checkpoint_path
            )
            # A copy: VecNormV2 adopts the loaded tensors and updates them in place.
            self._resume_env_state = copy.deepcopy(state["env_transform"])
        elif cfg.init_from:
            env_state = start_from(Path(cfg.init_from), cfg.obs.name, self.loss, self.optimizer, self.env)
            # Applied again once the collector exists, and sent to every collector process, as for a resume.
            self._resume_env_state = copy.deepcopy(env_state)
        # What the collectors and the evaluation after training run: the actor on the CPU, where the envs
        # are, whatever the learner's device; ``_push_weights`` refreshes it after each update.
        self.collection_actor = copy.deepcopy(self.actor).to("cpu")
        self.bc = (BehaviourCloning(cfg, self.actor, self.env, self.device, lambda: self.frames)
                   if uses_demonstrations(cfg.method) else None)
        self.bc_term = self.bc.term if self.bc is not None else None
        # Behaviour cloning comes first in a new run only (not a resumed one, nor one started from another's weights).
        self._pretrain_due = (self.bc is not None and cfg.method.bc_pretrain_epochs > 0 and state is None
                              and not cfg.init_from)
        self.metrics = MetricsLog(run_dir, cfg.logger, run_name=run_dir.name)
        if cfg.resume:
            # A hard kill leaves the records logged after the last checkpoint, which this run logs again.
            self.metrics.drop_after(self.frames)
        self._last_checkpoint = self.frames
        self.signals = StopSignals(lambda: (self.frames, self._last_checkpoint))

    @property
    def complete(self) -> bool:
        """Whether the run has done all it was set to: its frames, or for a run without reinforcement learning
        (method=bc) its behaviour cloning."""
        return self.frames >= self.cfg.collector.total_frames or not self.cfg.method.policy_gradient

    @property
    def stop_signal(self) -> int | None:
        """The signal (SIGINT or SIGTERM) that stopped training early, if one did."""
        return self.signals.stop_signal

    def _pretrain_bc(self) -> None:
        """Behaviour cloning before the first batch; the collectors start from its statistics and weights."""
        seeded = self.bc.pretrain()
        if seeded is not None:
            self._resume_env_state = seeded
        self.collection_actor.load_state_dict(self.actor.state_dict())
        self._pretrain_due = False

    def save(self) -> None:
        save_checkpoint(self.checkpoint_path, checkpoint_state(
            self.loss, self.optimizer, self.env, self.frames, self.iteration, self.elapsed, self.cfg, self.code_version,
        ))

    def _reseed(self) -> None:
        seed = derived_seed(self.cfg.seed, self.iteration)
        if self.in_process:
            self.env.set_seed(seed)
        torch.manual_seed(seed)

    def _push_weights(self, collector) -> None:
        """The learner's weights into the collectors' policy: copied into the CPU actor (which the in-process
        collector runs), then sent to every worker's own copy (CPU tensors)."""
        self.collection_actor.load_state_dict(self.actor.state_dict())
        if not self.in_process:
            collector.update_policy_weights_()

    def _set_lr(self, lr: float) -> None:
        for group in self.optimizer.param_groups:
            group["lr"] = lr

    def _update(self, batch, collector) -> dict:
        """One update on ``batch`` at the learning rate ``agent.ppo.lr_schedule`` gives, then the rate it adapts
        to for the next; the collectors get the new weights. Returns the update's losses and rate."""
        cfg, ppo = self.cfg, self.cfg.agent.ppo
        if self.bc_term is not None:
            fetch_worker_statistics(cfg, self.env, collector)  # the demonstrations are normalised as the batch is
        torch.set_num_threads(cfg.collector.update_threads)
        lr = scheduled_lr(ppo.lr, ppo.lr_schedule, self.frames, cfg.collector.total_frames,
                          self.optimizer.param_groups[0]["lr"])
        self._set_lr(lr)
        losses = ppo_update(
            self.loss, self.optimizer, batch.to(self.device), ppo.epochs,
            cfg.collector.frames_per_batch // ppo.minibatches, ppo.max_grad_norm,
            auxiliary=self.bc_term, advantage_per_epoch=ppo.advantage_per_epoch, max_kl=ppo.max_kl,
        )
        losses["lr"] = lr
        # Into the optimiser, so that a checkpoint keeps an adapted rate for the next update after a resume.
        self._set_lr(lr_after_update(ppo, lr, losses["kl_approx"]))
        if self.bc_term is not None:
            losses.update(self.bc_term.pop_stats())
        self._push_weights(collector)
        torch.set_num_threads(1)  # the in-process env and the policy's forward pass: one thread each
        return losses

    def _checkpoint_when_due(self, collector) -> None:
        """Checkpoint at the end, on a signal, and at every multiple of ``checkpoint_interval`` frames (so a
        resumed run checkpoints at the same frames), keeping frame-stamped copies (``checkpoints_kept``)."""
        cfg, signals = self.cfg, self.signals
        finished = self.frames >= cfg.collector.total_frames or signals.stop_signal is not None
        periodic = self.frames // cfg.checkpoint_interval > self._last_checkpoint // cfg.checkpoint_interval
        if not (finished or periodic or signals.checkpoint_asked):
            return
        fetch_worker_statistics(cfg, self.env, collector)
        self.save()
        self._last_checkpoint = self.frames
        if cfg.checkpoints_kept and (finished or periodic) and signals.stop_signal is None:
            keep_snapshot(self.checkpoint_path, self.frames, cfg.checkpoints_kept)
        if signals.checkpoint_asked and not finished:
            log.warning("SIGTERM in a submitit job: checkpoint written at %d frames, training goes on "
                        "(submitit requeues the job on its signal)", self.frames)
        signals.checkpoint_asked = False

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
        self.signals.install()
        collector = make_collector(cfg, self.collection_actor, remaining, self.env if self.in_process else None,
                                   self._resume_env_state, self.iteration)
        self.signals.take_back_sigterm()
        if self._resume_env_state is not None and self.in_process:
            # Building the collector reset the env, which fed the normaliser one more observation than the
            # interrupted run had seen at this point: put its statistics back.
            self.env.transform.load_state_dict(copy.deepcopy(self._resume_env_state))
        # Before the first batch: the pre-trained weights, and Ray's weight sync set up.
        self._push_weights(collector)
        self._reseed()
        bar = tqdm(total=total, initial=self.frames, unit="frame", disable=not cfg.logger.progress_bar, dynamic_ncols=True)
        history: list[dict] = []
        self._last_checkpoint = self.frames
        tick = time.perf_counter()
        try:
            for batch in collector:
                collect_seconds = time.perf_counter() - tick
                update_tick = time.perf_counter()
                losses = self._update(batch, collector)
                update_seconds = time.perf_counter() - update_tick
                self.frames += batch.numel()
                self.iteration += 1
                self.elapsed += collect_seconds + update_seconds
                record = iteration_record(batch, losses, self.frames, self.iteration, self.elapsed, collect_seconds,
                                          update_seconds, cfg.eval.success_window, self.env.base_env.object_names)
                history.append(record)
                self.metrics.write(record)
                bar.update(batch.numel())
                bar.set_postfix(fps=f"{record['fps']:.0f}", success=f"{record['success_rate']:.2f}")
                # Saved inside the loop, never after it: an exhausted collector may reset its env once more,
                # which would put one observation too many into the saved normaliser statistics.
                self._checkpoint_when_due(collector)
                if self.signals.stop_signal is not None:
                    log.warning("signal %d: checkpoint written at %d frames, exiting", self.signals.stop_signal,
                                self.frames)
                    break
                self._reseed()
                tick = time.perf_counter()
        # An error mid-run: keep what was learned. Not when submitit's requeue signal ends the process mid-batch
        # (a SystemExit, or its error when it does not requeue): that state would not continue as the run would
        # have gone on, so the last checkpoint stays.
        except Exception:
            if not self.signals.requeue_signalled:
                self.save()
            raise
        finally:
            bar.close()
            collector.shutdown()
            self.signals.restore()
        return self.summary(history)

    def summary(self, history: list[dict]) -> dict:
        return run_summary(history, self.frames, self.complete, self.elapsed)

    def close(self) -> None:
        self.metrics.close()
        if not self.env.is_closed:
            self.env.close()
