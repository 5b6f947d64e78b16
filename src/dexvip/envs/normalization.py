"""Running observation normalisation: TorchRL's ``VecNormV2``, whose statistics can hold after some frames.

Its statistics are an exponential mean over about the last ``1 / (1 - decay)`` samples: they follow the
observations as the policy changes. ``hold_after`` stops them after a number of training frames (why: with a
policy that grasps, a few batches of other episodes move the statistics of ``hand_aff_dist`` enough to undo its
grasp, results/noise_heavy.md).
"""

from __future__ import annotations

import torch
from tensordict import TensorDictBase
from torchrl.envs import Compose, VecNormV2

from dexvip.envs.noise import TRUE_STATE_PREFIX


class HeldVecNorm(VecNormV2):
    """``VecNormV2`` (TorchRL's own code, through its public ``freeze``) whose statistics hold after a number of
    training frames.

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
            if not self.frozen and int(self.steps) * frames_per_step >= frames:
                self.freeze()
            if not self._resetting:
                self.steps.add_(1)
        return super()._step(tensordict, next_tensordict)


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
