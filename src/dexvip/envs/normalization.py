"""Running observation normalisation: TorchRL's ``VecNormV2`` with a per-step cost that fits a small batch.

``VecNormV2`` updates and applies its statistics through TensorDict arithmetic: some twenty TensorDict-wide
operations per step, each with a fixed Python cost, which with five keys and ten worlds is more than the
arithmetic itself and is paid at every environment step. ``BatchVecNorm`` does the same operations in the
same order on each key's plain tensors. Its statistics, state dict and results are ``VecNormV2``'s to the bit
(tested), and every case it does not cover (decay 1, renamed keys, integer inputs, keys missing at reset,
per-world statistics) runs ``VecNormV2``'s own code.

Its statistics are an exponential mean over about the last ``1 / (1 - decay)`` samples: they follow the
observations as the policy changes. ``hold_after`` stops them after a number of training frames (why: with a
policy that grasps, a few batches of other episodes move the statistics of ``hand_aff_dist`` enough to undo its
grasp, results/noise_heavy.md).
"""

from __future__ import annotations

import math

import torch
from tensordict import TensorDict, TensorDictBase
from torchrl.envs import Compose, VecNormV2

from dexvip.envs.noise import TRUE_STATE_PREFIX


class BatchVecNorm(VecNormV2):
    """``VecNormV2(reduce_batch_dims=True)`` (one set of statistics, averaged over the batch) computed key by key.

    ``hold_after=(frames, frames_per_step)``: the statistics are updated over the first ``frames`` training
    frames and then hold, a step of this env being ``frames_per_step`` of them (its worlds times the collector
    processes, which step alike). The step count is a persistent buffer, present only then (checkpoints hold it,
    a resumed run keeps counting; older checkpoints load unchanged without it)."""

    def __init__(self, *args, hold_after: tuple[int, int] | None = None, **kwargs):
        super().__init__(*args, **kwargs)
        self.hold_after = None if hold_after is None else (int(hold_after[0]), int(hold_after[1]))
        self._resetting = False
        if self.hold_after is not None:
            self.register_buffer("steps", torch.zeros((), dtype=torch.long))

    def _reset(self, tensordict: TensorDictBase, tensordict_reset: TensorDictBase) -> TensorDictBase:
        self._resetting = True
        try:
            return super()._reset(tensordict, tensordict_reset)
        finally:
            self._resetting = False

    def _step(self, tensordict: TensorDictBase, next_tensordict: TensorDictBase) -> TensorDictBase:
        if self.hold_after is not None:
            frames, frames_per_step = self.hold_after
            # Once held, for good (an evaluation's freeze() is not undone either).
            self.frozen = self.frozen or int(self.steps) * frames_per_step >= frames
            if not self._resetting:
                self.steps += 1
        return super()._step(tensordict, next_tensordict)

    def _covered(self, data: TensorDictBase) -> bool:
        return (
            self.reduce_batch_dims
            and data.ndim > 0
            and 0.0 < self.decay < 1.0
            and not self.missing_tolerance
            and list(self.out_keys[: len(self.in_keys)]) == list(self.in_keys)
            and all(value.dtype.is_floating_point for value in data.values(True, True))
        )

    def _stateful_update(self, data: TensorDictBase) -> None:
        if self.frozen:
            return
        if not self._covered(data):
            return super()._stateful_update(data)
        n = data.numel()
        dims = tuple(range(data.ndim))
        weight = 1 - self.decay**n
        for key, value in data.items(True, True):
            self._count.get(key).add_(n)
            self._loc.get(key).lerp_(value.mean(dim=dims), weight)
            self._var.get(key).lerp_(value.pow(2).mean(dim=dims), weight)

    def _stateful_norm(self, data: TensorDictBase) -> TensorDictBase:
        if not self._covered(data):
            return super()._stateful_norm(data)
        log_decay = math.log(self.decay)
        normalised = {}
        for key, value in data.items(True, True):
            loc, var = self._loc.get(key), self._var.get(key)
            bias_correction = (1 - (self._count.get(key) * log_decay).exp()).to(value.dtype)
            var = (var - loc.pow(2)) / bias_correction
            loc = loc / bias_correction
            normalised[key] = (value - loc) / var.sqrt().clamp_min(self.eps)
        return TensorDict(normalised, batch_size=data.batch_size)


# How ``VecNormV2`` names a key's statistics in its state dict (``loc.-|-.joint_pos``).
_STATISTIC_SEPARATOR = ".-|-."


def transferred_state(source: dict, target: Compose) -> dict:
    """The state dict of ``target`` (an env's transforms) with another run's observation statistics: those of
    the ``VecNormV2`` in ``source`` (the ``env_transform`` of that run's checkpoint), key by key. A noise-free
    copy the target normalises (``true_<key>``, for a true-state critic) that the source has no statistics of
    takes the source's ``<key>``: a run without noise observed the true state. Every other transform keeps the
    target's own state (a noise ramp starts anew), and statistics the target has no key for are left out. A key
    the target normalises that the source has no statistics of raises ``KeyError`` naming it."""
    state = target.state_dict()
    source_prefix = normaliser_prefix(source)
    target_prefix = normaliser_prefix(state)
    if source_prefix is None or target_prefix is None:
        raise KeyError("no observation normaliser in " + ("the checkpoint" if source_prefix is None else "this run"))
    statistics = source[source_prefix + "_extra_state"]
    transferred = {}
    for name in state[target_prefix + "_extra_state"]:
        kind, key = name.split(_STATISTIC_SEPARATOR, 1)
        fallback = f"{kind}{_STATISTIC_SEPARATOR}{key.removeprefix(TRUE_STATE_PREFIX)}"
        if name not in statistics and fallback not in statistics:
            raise KeyError(f"statistics of observation {key!r}")
        transferred[name] = statistics[name if name in statistics else fallback].clone()
    state[target_prefix + "_extra_state"] = transferred
    state[target_prefix + "initialized"] = source[source_prefix + "initialized"].clone()
    return state


def normaliser_prefix(state: dict) -> str | None:
    """The state-dict prefix (``transforms.<i>.``) of the observation normaliser in a ``Compose``'s state."""
    for name, value in state.items():
        if name.endswith("._extra_state") and isinstance(value, dict) and any(_STATISTIC_SEPARATOR in k for k in value):
            return name.removesuffix("_extra_state")
    return None
