"""PPO for DexVIP: the clipped loss with GAE, and one update over a collected batch.

The update follows TorchRL's reference PPO: at every epoch GAE is recomputed over the whole batch with the
current critic (values of the same data improve from one epoch to the next), or once per batch before the
first epoch (CleanRL's PPO: the critic's passes over the batch cost once instead of at every epoch); then
the batch is flattened, shuffled and split into minibatches; each minibatch takes one Adam step on
``loss_objective + loss_critic + loss_entropy`` after clipping the gradient norm.
"""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Callable
from typing import Any

import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModule
from torchrl.modules import ProbabilisticActor
from torchrl.objectives import ClipPPOLoss
from torchrl.objectives.value import GAE

from dexvip.agents.models import encoder_rereads, shares_encoder, single_pass_networks
from dexvip.errors import UserError

LOSS_TERMS = ("loss_objective", "loss_critic", "loss_entropy")
DIAGNOSTICS = ("entropy", "kl_approx", "clip_fraction", "explained_variance")
# What GAE writes into a batch and the loss reads.
GAE_OUTPUTS = ("advantage", "value_target", "state_value", "shifted_valid")
# Value-network time slots beyond a row's length for the single-call GAE (see ``make_ppo_loss``).
SHIFTED_GAE_SLOTS = 8


class PPOConfigError(UserError):
    """A PPO setting is invalid."""


def make_ppo_loss(actor: ProbabilisticActor, critic: TensorDictModule, ppo_cfg: Any) -> tuple[ClipPPOLoss, GAE]:
    """The clipped PPO loss and its GAE advantage module (the loss's value estimator).

    ``ppo_cfg`` fields: ``gamma`` (0.99), ``lmbda`` (0.95), ``clip_epsilon`` (0.2), ``entropy_coeff`` (1e-3),
    ``critic_coeff`` (0.5), ``normalize_advantage`` (bool: standardise the advantage per minibatch) and
    ``critic_loss`` (``l2``: the squared error to the GAE value target; ``smooth_l1``: the Huber loss with
    threshold 1, whose gradient stops growing with errors beyond 1 in the scaled return's units), times
    ``critic_coeff``. With a shared encoder the loss runs it once per minibatch (``single_pass_networks``; a
    second time over true-state copies that differ from the actor's inputs); GAE runs the whole critic.
    """
    shared = shares_encoder(actor, critic) or encoder_rereads(actor, critic)
    loss_actor, loss_critic = single_pass_networks(actor, critic) if shared else (actor, critic)
    loss = ClipPPOLoss(
        loss_actor,
        loss_critic,
        clip_epsilon=ppo_cfg.clip_epsilon,
        entropy_coeff=ppo_cfg.entropy_coeff,
        critic_coeff=ppo_cfg.critic_coeff,
        loss_critic_type=_choice(ppo_cfg.critic_loss),
        normalize_advantage=bool(ppo_cfg.normalize_advantage),
    )
    # One critic call over the T observations of a row and its final next observation, instead of one over
    # the T observations and one over the T next ones (which are the same but for episode ends): half the
    # critic's compute. Each episode ending by truncation inside a row takes one extra slot; rows with more
    # such ends than slots would have their last samples masked out, so the budget is set far above the
    # diverged episodes a 200-step row sees (tested against the plain two-call GAE).
    advantage = GAE(
        gamma=ppo_cfg.gamma, lmbda=ppo_cfg.lmbda, value_network=critic, average_gae=False, shifted=True,
        shifted_budget=SHIFTED_GAE_SLOTS,
    )
    loss.make_value_estimator(advantage)
    return loss, advantage


# The loss's critic of a true-state value (``ValueOverTrueState``) holds the value head under this name.
_VALUE_HEAD = "critic_network_params.value_head."
_CRITIC = "critic_network_params."


def transferred_weights(source: dict[str, torch.Tensor], loss: ClipPPOLoss) -> dict[str, torch.Tensor]:
    """The state dict of ``loss`` with the weights of ``source`` (another run's loss state) whose critic may read
    other inputs: the value head alone (the paper's critic, a run without noise) and the value head inside
    ``ValueOverTrueState`` hold the same weights under two names, and that wrapper's encoder is the actor's
    (the same tensors), so it takes the actor's weights. A weight found under neither name raises ``KeyError``."""
    target = loss.state_dict(keep_vars=True)
    transferred = {}
    for key, value in target.items():
        if key.startswith(_VALUE_HEAD):
            alias = _CRITIC + key.removeprefix(_VALUE_HEAD)
        elif key.startswith(_CRITIC):
            alias = _VALUE_HEAD + key.removeprefix(_CRITIC)
        else:
            alias = key
        shared = [other for other, tensor in target.items() if other in source and other != key
                  and tensor.data_ptr() == value.data_ptr()]
        name = key if key in source else alias if alias in source else shared[0] if shared else None
        if name is None:
            raise KeyError(f"weights of {key}")
        transferred[key] = source[name]
    return transferred


def _choice(value: Any) -> str:
    """A config choice as a string: an enum member under the structured config, its name in a bare one."""
    return getattr(value, "value", value)


def scheduled_lr(lr: float, schedule: Any, frames: int, total_frames: int, current: float | None = None) -> float:
    """The learning rate of the update that follows ``frames`` collected frames of a ``total_frames`` run:
    ``lr`` throughout (``constant``), ``lr * (1 - frames / total_frames)`` (``linear``: ``lr`` at the first
    update, ``lr / iterations`` at the last), or ``current``, the rate the last update left (``adaptive``:
    ``lr`` before the first update; see ``lr_after_update``)."""
    name = _choice(schedule)
    if name == "constant":
        return lr
    if name == "linear":
        return lr * max(0.0, 1.0 - frames / total_frames)
    if name == "adaptive":
        return lr if current is None else min(current, lr)
    raise PPOConfigError(f"agent.ppo.lr_schedule: unknown schedule {name!r} (constant, linear or adaptive)")


def lr_after_update(ppo_cfg: Any, lr: float, kl: float) -> float:
    """The rate an update leaves for the next: ``lr`` itself but under ``lr_schedule=adaptive``, where ``kl`` is
    the update's mean approximate KL.

    The adaptive rule is rl_games' (IsaacGymEnvs' dexterous hands train with it): ``lr / lr_factor`` when the
    update moved the policy more than ``2 * lr_kl_target``, ``lr * lr_factor`` when less than ``lr_kl_target /
    2``, else unchanged; here between ``lr_min`` and the configured ``lr`` (never above it), so that it only
    slows updates that move the policy far, and is otherwise the constant rate. rl_games adapts per epoch;
    this once per update, from the KL the run logs.
    """
    if _choice(ppo_cfg.lr_schedule) != "adaptive":
        return lr
    if kl > 2 * ppo_cfg.lr_kl_target:
        return max(lr / ppo_cfg.lr_factor, ppo_cfg.lr_min)
    if kl < ppo_cfg.lr_kl_target / 2:
        return min(lr * ppo_cfg.lr_factor, ppo_cfg.lr)
    return lr


def _root_keys(keys) -> list[str]:
    return [key for key in keys if isinstance(key, str)]


def ppo_update(
    loss: ClipPPOLoss,
    optimizer: torch.optim.Optimizer,
    batch: TensorDictBase,
    epochs: int,
    minibatch_size: int,
    max_grad_norm: float,
    auxiliary: Callable[[TensorDictBase], dict[str, torch.Tensor]] | None = None,
    advantage_per_epoch: bool = True,
    max_kl: float | None = None,
) -> dict[str, float]:
    """Run ``epochs`` passes of minibatch PPO over ``batch``; return the means over the minibatch steps.

    ``auxiliary``, if given, is called at every minibatch with the epoch's flattened batch (its advantages
    written) and returns extra weighted loss terms (e.g. DAPG's behaviour cloning, ``{"loss_bc": ...}``) that are
    added to the minimised total and averaged like the rest.

    ``batch`` is collector data with time as its last batch dimension (e.g. ``[envs, T]``), holding the
    actor's ``action_log_prob`` and the ``"next"`` observations, rewards and done flags. GAE is computed with
    ``loss.value_estimator`` at each epoch (``advantage_per_epoch``) or once before the first, and writes
    ``advantage``, ``value_target`` and ``state_value`` into ``batch``. Shuffling uses torch's global RNG.

    ``max_kl`` (None: every planned step is taken, TorchRL's and the paper's PPO) ends the update at the first
    minibatch after the first whose approximate KL divergence from the collecting policy exceeds it, without
    that minibatch's step (Stable-Baselines3's ``target_kl`` rule, with the bound given directly): one update
    then cannot move the policy far from the one that collected its data, however large a gradient it meets.

    Returned keys: ``loss_objective``, ``loss_critic``, ``loss_entropy``, ``loss_total`` (their sum, what is
    minimised), ``entropy``, ``kl_approx``, ``clip_fraction``, ``explained_variance``, ``grad_norm`` (the
    norm before clipping), the means over the steps taken; with ``max_kl``, ``update_fraction`` (the share of
    the planned steps taken).
    """
    frames = batch.numel()
    if minibatch_size < 1 or frames % minibatch_size:
        raise PPOConfigError(f"minibatch_size {minibatch_size} must divide the batch of {frames} frames")
    if epochs < 1:
        raise PPOConfigError(f"epochs must be >= 1, got {epochs}")
    params = [p for group in optimizer.param_groups for p in group["params"]]
    sums: dict[str, float] = defaultdict(float)
    steps = 0
    stopped = False
    for epoch in range(epochs):
        if stopped:
            break
        if epoch == 0 or advantage_per_epoch:
            with torch.no_grad():
                loss.value_estimator(batch)
            # Minibatches carry only what the loss reads: indexing a batch costs per key, and collected data
            # has some fifty (rewards by term, flags, the next observations).
            flat = batch.select(*_root_keys(loss.in_keys), *GAE_OUTPUTS, strict=False).reshape(-1)
        for index in torch.randperm(frames, device=flat.device).split(minibatch_size):
            out = loss(flat[index])
            if max_kl is not None and steps and out["kl_approx"].item() > max_kl:
                stopped = True
                break
            total = sum(out[term] for term in LOSS_TERMS)
            extra = auxiliary(flat) if auxiliary is not None else {}
            for term, value in extra.items():
                total = total + value
                sums[term] += value.item()
            optimizer.zero_grad()
            total.backward()
            grad_norm = torch.nn.utils.clip_grad_norm_(params, max_grad_norm)
            optimizer.step()
            for term in LOSS_TERMS:
                sums[term] += out[term].item()
            sums["loss_total"] += total.item()
            for key in DIAGNOSTICS:
                sums[key] += out[key].float().mean().item()
            sums["grad_norm"] += grad_norm.item()
            steps += 1
    stats = {key: value / steps for key, value in sums.items()}
    if max_kl is not None:
        stats["update_fraction"] = steps / (epochs * (frames // minibatch_size))
    return stats
