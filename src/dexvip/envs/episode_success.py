"""Which training episodes succeed, as the env's steps arrive: the state a success-driven curriculum keeps.

An episode succeeds as training success counts it (``dexvip.sim.grasp_success``): ``grasped`` at each of its
last ``window`` steps. The transforms that follow training success step by step (the noise ramp of
``noise_schedule=success_every_object_deadline``, the object sampling of ``object_sampling=balanced``) each
keep one of these.
"""

from __future__ import annotations

import torch
from tensordict import TensorDictBase

from dexvip.sim.grasp_success import succeeded


class GraspedRuns:
    """Each world's current run of consecutive grasped steps. Not persistent: a resumed run starts new
    episodes, so a checkpoint needs none of it."""

    def __init__(self, window: int):
        self.window = int(window)
        self._steps: torch.Tensor | None = None

    def reset(self, tensordict: TensorDictBase | None) -> None:
        """Restart the runs of the worlds a (partial) reset starts anew; all of them without a ``_reset`` mask."""
        reset = tensordict.get("_reset", None) if tensordict is not None else None
        if self._steps is not None and reset is not None:
            self._steps = torch.where(reset.reshape(self._steps.shape), 0, self._steps)
        else:
            self._steps = None

    def step(self, next_tensordict: TensorDictBase) -> tuple[torch.Tensor, torch.Tensor]:
        """After one env step: the mask of worlds whose episode ended (``done``) and, for each of those in
        order, whether it succeeded."""
        grasped = next_tensordict.get("grasped").reshape(-1)
        steps = self._steps if self._steps is not None else torch.zeros(grasped.shape, dtype=torch.long)
        steps = torch.where(grasped, steps + 1, 0)
        done = next_tensordict.get("done").reshape(-1)
        # The env's ``grasped`` is False from a divergence on, so a run counts valid grasps only.
        success = succeeded(steps[done], self.window)
        self._steps = torch.where(done, 0, steps)
        return done, success


def update_success_rates(rates: torch.Tensor, indices: list[int], succeeded: list[bool], horizon: int) -> None:
    """Move each ``rates[indices[i]]`` (an exponential mean of episode success, horizon ``horizon`` episodes)
    towards the ``i``-th finished episode's outcome, in order."""
    for index, success in zip(indices, succeeded):
        rates[index] += (float(success) - rates[index]) / horizon
