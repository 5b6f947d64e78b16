"""Which object each training episode gets: uniformly at random (the paper's, ``object_sampling=uniform``), or
more often those the policy fails on (``object_sampling=balanced``, ours)."""

from __future__ import annotations

import numpy as np
import torch
from tensordict import TensorDictBase
from torchrl.envs.transforms import Transform

from dexvip.envs.episode_success import GraspedRuns, update_success_rates
from dexvip.errors import UserError


class ObjectSamplingConfigError(UserError):
    """A bad ``object_sampling.*`` setting."""


class FailureWeightedObjects(Transform):
    """Draws each new training episode's object with weight ``1 - s_i + smoothing``, normalised, where ``s_i`` is
    the success rate of this process's recent training episodes of object ``i`` (an exponential mean over its
    episodes, horizon ``episodes``; 0 before its first). Objects the policy grasps alike are drawn alike; one
    it fails while it grasps the others is drawn up to ``(1 + smoothing) / smoothing`` times as often as each of
    those. An episode succeeds as training success counts it (grasped at each of its last ``window`` steps).
    The rates are a persistent buffer (checkpoints hold them, a resumed run continues); each collector process
    weighs its own worlds' episodes, as each counts its own normaliser statistics.

    Why: on a set of easy and hard objects a uniform draw gives the hard one a third of the episodes however
    far behind it is; here the policy practises what it cannot do yet (a success-driven curriculum over
    objects, as prioritised level replay is over levels)."""

    def __init__(self, n_objects: int, episodes: int, smoothing: float, window: int):
        if int(episodes) != episodes or episodes < 1:
            raise ObjectSamplingConfigError(f"object_sampling.episodes must be a positive integer, got {episodes}")
        if not smoothing > 0:
            raise ObjectSamplingConfigError(f"object_sampling.smoothing must be > 0, got {smoothing}")
        super().__init__(in_keys=[], out_keys=[])
        self.episodes, self.smoothing = int(episodes), float(smoothing)
        self.register_buffer("success_rate", torch.zeros(n_objects, dtype=torch.float64))
        self._runs = GraspedRuns(window)

    @property
    def weights(self) -> np.ndarray:
        """The probability of each object (the env's order) for the episodes that start next."""
        weights = 1.0 - self.success_rate.numpy() + self.smoothing
        return weights / weights.sum()

    def _reset_env_preprocess(self, tensordict: TensorDictBase | None) -> TensorDictBase | None:
        # Before the base env's reset, which draws the new episodes' objects.
        self.parent.base_env.set_object_weights(self.weights)
        return tensordict

    def _reset(self, tensordict: TensorDictBase, tensordict_reset: TensorDictBase) -> TensorDictBase:
        self._runs.reset(tensordict)
        return tensordict_reset

    def _step(self, tensordict: TensorDictBase, next_tensordict: TensorDictBase) -> TensorDictBase:
        done, succeeded = self._runs.step(next_tensordict)
        if done.any():
            objects = next_tensordict.get("object_index").reshape(-1)[done].tolist()
            update_success_rates(self.success_rate, objects, succeeded.tolist(), self.episodes)
        return next_tensordict


def make_object_sampler(sampling_cfg, n_objects: int, success_window: int) -> FailureWeightedObjects | None:
    """The training transform ``object_sampling`` asks for: none for ``uniform`` (the task's own draw)."""
    name = sampling_cfg.name
    if name == "uniform":
        return None
    if name == "balanced":
        return FailureWeightedObjects(n_objects, sampling_cfg.episodes, sampling_cfg.smoothing, success_window)
    raise ObjectSamplingConfigError(f"object_sampling.name: unknown {name!r} (uniform or balanced)")
