"""Running observation normalisation: TorchRL's ``VecNormV2`` with a per-step cost that fits a small batch.

``VecNormV2`` updates and applies its statistics through TensorDict arithmetic: some twenty TensorDict-wide
operations per step, each with a fixed Python cost, which with five keys and ten worlds is more than the
arithmetic itself and is paid at every environment step. ``BatchVecNorm`` does the same operations in the
same order on each key's plain tensors. Its statistics, state dict and results are ``VecNormV2``'s to the bit
(tested), and every case it does not cover (decay 1, renamed keys, integer inputs, keys missing at reset,
per-world statistics) runs ``VecNormV2``'s own code.
"""

from __future__ import annotations

import math

from tensordict import TensorDict, TensorDictBase
from torchrl.envs import Compose, VecNormV2

from dexvip.envs.noise import TRUE_STATE_PREFIX


class BatchVecNorm(VecNormV2):
    """``VecNormV2(reduce_batch_dims=True)`` (one set of statistics, averaged over the batch) computed key by key."""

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
