"""Running observation normalisation: TorchRL's ``VecNormV2`` with a per-step cost that fits a small batch.

``VecNormV2`` updates and applies its statistics through TensorDict arithmetic: some twenty TensorDict-wide
operations per step, each a small tensor operation per key with a fixed cost, which with five to nine keys and
ten worlds is far more than the arithmetic itself and is paid at every environment step. ``BatchVecNorm`` does
the same operations in the same order once, on all keys' values side by side in one tensor (but the batch
means, taken key by key as VecNormV2 does): the keys' statistics are views into one buffer each
(``_PackedStatistics``). Its statistics, state dict and results are ``VecNormV2``'s to the bit (tested), and
every case it does not cover (decay 1, renamed keys, integer inputs, keys missing at reset, per-world
statistics, several batch dimensions, statistics shared with another process) runs ``VecNormV2``'s own code.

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
    """``VecNormV2(reduce_batch_dims=True)`` (one set of statistics, averaged over the batch) computed on all keys
    at once.

    ``hold_after=(frames, frames_per_step)``: the statistics are updated over the first ``frames`` training
    frames and then hold, a step of this env being ``frames_per_step`` of them (its worlds times the collector
    processes, which step alike). The step count is a persistent buffer, present only then (checkpoints hold it,
    a resumed run keeps counting; older checkpoints load unchanged without it)."""

    def __init__(self, *args, hold_after: tuple[int, int] | None = None, **kwargs):
        super().__init__(*args, **kwargs)
        self.hold_after = None if hold_after is None else (int(hold_after[0]), int(hold_after[1]))
        self._resetting = False
        # Statistics handed in by another process are updated in place there: they keep VecNormV2's own code.
        self._packable = kwargs.get("shared_data") is None
        self._packed: _PackedStatistics | None = None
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
            if not self.frozen and int(self.steps) * frames_per_step >= frames:
                self.frozen = True
            if not self._resetting:
                self.steps.add_(1)
        values = self._covered_values(next_tensordict)
        if values is None:
            return super()._step(tensordict, next_tensordict)
        with self.lock:
            packed = self._packed_statistics()
            side_by_side = packed.side_by_side(values, next_tensordict.shape[0])
            if not self.frozen:
                n = next_tensordict.numel()
                weight = 1 - self.decay**n
                packed.count.add_(n)
                # The batch means key by key, each in its own shape: torch sums a [batch, sum of sizes] tensor's
                # columns in another order than a key's own (another last bit, from 10 worlds on).
                packed.loc.lerp_(torch.cat([value.mean(dim=0).reshape(-1) for value in values]), weight)
                packed.var.lerp_(torch.cat([value.pow(2).mean(dim=0).reshape(-1) for value in values]), weight)
            # VecNormV2._norm's operations in its order, each key's count standing for each of its values.
            bias_correction = (1 - (packed.count * math.log(self.decay)).exp()).to(side_by_side.dtype)
            bias_correction = bias_correction.index_select(0, packed.key_of_value)
            var = (packed.var - packed.loc.pow(2)) / bias_correction
            loc = packed.loc / bias_correction
            normalised = (side_by_side - loc) / var.sqrt().clamp_min(self.eps)
            for key, value in packed.by_key(normalised).items():
                next_tensordict.set(key, value)
        return next_tensordict

    def _covered_values(self, data: TensorDictBase) -> list[torch.Tensor] | None:
        """The values of the normalised keys, when this step is one the packed statistics compute as VecNormV2
        does; None for the rest (VecNormV2's own code runs them)."""
        if not (
            self._packable
            and self.stateful
            and self._loc is not None
            and self.reduce_batch_dims
            and data.ndim == 1
            and 0.0 < self.decay < 1.0
            and not self.missing_tolerance
            and list(self.out_keys[: len(self.in_keys)]) == list(self.in_keys)
        ):
            return None
        values = [data.get(key, None) for key in self.in_keys]
        if any(value is None for value in values) or not all(isinstance(key, str) for key in self.in_keys):
            return None
        dtype = values[0].dtype
        if not dtype.is_floating_point or any(value.dtype != dtype for value in values):
            return None
        return values

    def _packed_statistics(self) -> _PackedStatistics:
        """The statistics packed, repacked whenever they were replaced (loaded, cloned, moved) since."""
        packed = self._packed
        if packed is None or not packed.holds(self._loc, self._var, self._count):
            packed = self._packed = _PackedStatistics(list(self.in_keys), self._loc, self._var, self._count)
            self._loc, self._var, self._count = packed.loc_views, packed.var_views, packed.count_views
        return packed


class _PackedStatistics:
    """``VecNormV2``'s statistics of some keys, each kind in one flat buffer: ``loc`` and ``var`` (the keys'
    values one after the other, in ``keys`` order) and ``count`` (one per key). ``loc_views``, ``var_views`` and
    ``count_views`` are TensorDicts of the normaliser's own layout whose entries are views into those buffers:
    its state dict, and VecNormV2's own code (at resets), read and update the statistics there. Packing copies
    the values as they are."""

    def __init__(self, keys: list[str], loc: TensorDictBase, var: TensorDictBase, count: TensorDictBase):
        self.keys = keys
        self.shapes = [loc.get(key).shape for key in keys]
        sizes = [loc.get(key).numel() for key in keys]
        self.sizes = sizes
        self.key_of_value = torch.repeat_interleave(torch.arange(len(keys)), torch.tensor(sizes))
        shared = all(value.is_shared() for stats in (loc, var, count) for value in stats.values(True, True))
        self.loc = torch.cat([loc.get(key).reshape(-1) for key in keys])
        self.var = torch.cat([var.get(key).reshape(-1) for key in keys])
        self.count = torch.stack([count.get(key) for key in keys])
        if shared:  # as VecNormV2 keeps loaded statistics
            for buffer in (self.loc, self.var, self.count):
                buffer.share_memory_()
        self.loc_views = TensorDict(self.by_key(self.loc), batch_size=[])
        self.var_views = TensorDict(self.by_key(self.var), batch_size=[])
        self.count_views = TensorDict(dict(zip(keys, self.count.unbind())), batch_size=[])

    def holds(self, loc: TensorDictBase, var: TensorDictBase, count: TensorDictBase) -> bool:
        """Whether these are the normaliser's current statistics."""
        return loc is self.loc_views and var is self.var_views and count is self.count_views

    def side_by_side(self, values: list[torch.Tensor], batch: int) -> torch.Tensor:
        """The keys' values (in ``keys`` order) as one ``[batch, sum of sizes]`` tensor."""
        return torch.cat([value if value.ndim == 2 else value.reshape(batch, -1) for value in values], dim=1)

    def by_key(self, packed: torch.Tensor) -> dict[str, torch.Tensor]:
        """Views of a ``[..., sum of sizes]`` tensor per key, in each key's own shape."""
        lead = packed.shape[:-1]
        parts = packed.split(self.sizes, dim=-1)
        return {
            key: part if len(shape) == 1 else part.view(*lead, *shape)
            for key, part, shape in zip(self.keys, parts, self.shapes)
        }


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


def state_seeded_from(state: dict, frames: TensorDictBase, decay: float) -> dict:
    """The state dict of an env's transforms (``state``) with its observation statistics updated by ``frames``
    (raw observations, batch ``[M]``) as ``VecNormV2`` updates them on one batch of M observations: the count
    grows by M, the means of the values and of their squares move towards the frames' by ``1 - decay^M``. A
    noise-free copy (``true_<key>``) takes the frames of ``<key>`` (demonstrations are noise-free); a key the
    frames lack raises ``KeyError`` naming it. Why: a policy cloned from demonstrations reads them on the scale
    of these statistics, and with those of the first reset alone (touch and velocities all but constant) that
    scale is meaningless and moves under it as soon as training collects."""
    prefix = normaliser_prefix(state)
    if prefix is None:
        raise KeyError("no observation normaliser in this run")
    statistics = dict(state[prefix + "_extra_state"])
    n = len(frames)
    weight = 1 - decay**n
    for name in list(statistics):
        kind, key = name.split(_STATISTIC_SEPARATOR, 1)
        if kind != "count":
            continue
        source = key.removeprefix(TRUE_STATE_PREFIX)
        if source not in frames.keys():
            raise KeyError(f"observation {source!r}")
        values = frames[source].to(statistics[f"loc{_STATISTIC_SEPARATOR}{key}"].dtype)
        for stat, target in (("loc", values.mean(dim=0)), ("var", values.pow(2).mean(dim=0))):
            entry = f"{stat}{_STATISTIC_SEPARATOR}{key}"
            statistics[entry] = statistics[entry].clone().lerp_(target.reshape(statistics[entry].shape), weight)
        statistics[name] = statistics[name].clone() + n
    return {**state, prefix + "_extra_state": statistics}
