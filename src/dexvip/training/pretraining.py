"""Behaviour cloning in a training run: DAPG's first phase and its augmented term (``method=dapg``), and all of
``method=bc``, on the demonstrations of ``method.demos`` (or the oracle's, recorded on first use)."""

from __future__ import annotations

import copy
import logging
from collections.abc import Callable

from omegaconf import DictConfig
from torchrl.envs import VecNormV2

from dexvip.agents.bc import BehaviourCloningTerm, dapg_weight, pretrain
from dexvip.agents.models import motor_inputs
from dexvip.envs.normalization import state_seeded_from
from dexvip.sim.world import action_mode_name, load_assets
from dexvip.training.demos import DemoError, cached_oracle_demos, load_demos, normalized

log = logging.getLogger("dexvip.train")


def uses_demonstrations(method: DictConfig) -> bool:
    """Whether ``method`` clones demonstrations: before reinforcement learning, or as DAPG's augmented term."""
    return method.bc_weight_initial > 0 or method.bc_pretrain_epochs > 0


def load_run_demos(cfg: DictConfig):
    """The demonstrations of ``method.demos`` (or the oracle's, recorded on first use), checked at start."""
    method = cfg.method
    assets = load_assets(cfg.objects)
    path = method.demos or cached_oracle_demos(cfg.env, assets, method.demos_per_object, report=log.info)
    demos = load_demos(path, assets, action_mode_name(cfg.env))
    missing = [key for key in motor_inputs(cfg.agent.model) if key not in demos.frames.keys()]
    if missing:
        raise DemoError(f"demonstrations {path} lack {missing}, which agent.model.motor_inputs reads")
    for target, source in demos.source_of.items():
        if target != source:
            log.info("demonstrations: none of %s, using those of %s", target, source)
    return demos


class BehaviourCloning:
    """A run's demonstrations and what it does with them: ``pretrain`` (DAPG's first phase) and ``term`` (DAPG's
    augmented term, or None when ``method.bc_weight_initial`` is 0). The demonstrations are normalised as the
    collected observations are, by the statistics of ``env`` (the training process's), on the learner's
    ``device``; ``frames`` gives the run's collected frames, which the term's weight decays over."""

    def __init__(self, cfg: DictConfig, actor, env, device, frames: Callable[[], int]):
        self.cfg = cfg
        self.actor = actor
        self.env = env
        self.device = device
        self.demos = load_run_demos(cfg)
        self.term = self._make_term(frames) if cfg.method.bc_weight_initial > 0 else None

    def _vecnorm(self) -> VecNormV2 | None:
        return next((t for t in self.env.transform if isinstance(t, VecNormV2)), None)

    def normalised(self, frames):
        """Demonstration ``frames`` as the policy sees observations: normalised, on the learner's device."""
        vecnorm = self._vecnorm()
        return (normalized(frames, vecnorm) if vecnorm is not None else frames).to(self.device)

    def _make_term(self, frames: Callable[[], int]) -> BehaviourCloningTerm:
        """DAPG's augmented term on the demonstrations, its weight ``λ0 · λ1^k · max A`` at the run's frames."""
        method = self.cfg.method
        size = self.cfg.collector.frames_per_batch // self.cfg.agent.ppo.minibatches

        def weight(max_advantage: float) -> float:
            return dapg_weight(method.bc_weight_initial, method.bc_weight_decay, frames(),
                               method.dapg_iteration_frames, max_advantage)

        return BehaviourCloningTerm(
            self.actor, lambda: self.normalised(self.demos.sample(size)), weight,
            standardized_advantage=bool(self.cfg.agent.ppo.normalize_advantage),
        )

    def pretrain(self) -> dict | None:
        """DAPG's first phase (and all of method=bc): the observation statistics start from the demonstrations',
        then ``bc_pretrain_epochs`` epochs of behaviour cloning of the actor. Returns a copy of the env state the
        statistics were seeded to, which the collectors start from (None without a normaliser)."""
        method = self.cfg.method
        vecnorm = self._vecnorm()
        seeded_copy = None
        if vecnorm is not None:
            if not vecnorm.initialized:
                self.env.reset()
            seeded = state_seeded_from(self.env.transform.state_dict(), self.demos.frames, vecnorm.decay)
            self.env.transform.load_state_dict(seeded)
            # A copy: VecNormV2 adopts the loaded tensors and updates them in place.
            seeded_copy = copy.deepcopy(seeded)
        error = pretrain(
            self.actor, lambda size: [self.normalised(f) for f in self.demos.epoch(size)],
            self.demos.frames["action"] if method.bc_std_from_demos else None, method.bc_pretrain_epochs,
            method.bc_pretrain_batch_size, method.bc_pretrain_lr,
        )
        std = (f"set to the demonstrations' (mean {float(self.demos.frames['action'].std(dim=0).mean()):.3f})"
               if method.bc_std_from_demos else "kept (method.bc_std_from_demos=false)")
        log.info("behaviour cloning: %d epochs over %d demonstration frames (batch %d, lr %g), mean action's "
                 "squared error %.4f -> %.4f; the action std %s", method.bc_pretrain_epochs, len(self.demos.frames),
                 method.bc_pretrain_batch_size, method.bc_pretrain_lr, error[0], error[-1], std)
        return seeded_copy
