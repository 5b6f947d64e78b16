"""Behaviour cloning on demonstrations, the imitation half of DAPG (Rajeswaran et al. 2018).

DAPG adds to the policy-gradient objective a behaviour-cloning term on demonstration state–action pairs,
weighted ``λ0 · λ1^k`` at iteration ``k``: early updates lean on the demonstrations, later ones on the
reward. Here the term is the mean negative log-likelihood of the demonstrated actions under the current
policy, on observations normalised with the training env's current statistics.
"""

from __future__ import annotations

from collections.abc import Callable

import torch
from tensordict import TensorDictBase
from torchrl.modules import ProbabilisticActor


def dapg_weight(initial: float, decay: float, iteration: int) -> float:
    """``λ0 · λ1^k``: the weight of the behaviour-cloning term at iteration ``k`` (0-based)."""
    return initial * decay**iteration


def bc_loss(actor: ProbabilisticActor, demos: TensorDictBase) -> torch.Tensor:
    """Mean negative log-likelihood of ``demos["action"]`` under ``actor`` given the demos' observations."""
    distribution = actor.get_dist(demos.clone(False))
    return -distribution.log_prob(demos["action"]).mean()


class BehaviourCloningTerm:
    """An auxiliary term for ``ppo_update``: ``weight() * bc_loss`` on a fresh demo minibatch per call.

    It returns the weighted term (``loss_bc``, what is minimised) and keeps the mean unweighted negative
    log-likelihood since the last ``pop_nll()`` (``bc_nll``, what shows whether imitation improves).
    """

    def __init__(self, actor: ProbabilisticActor, sample_demos: Callable[[], TensorDictBase], weight: Callable[[], float]):
        self._actor = actor
        self._sample = sample_demos
        self._weight = weight
        self._nll_sum = 0.0
        self._calls = 0

    def __call__(self) -> dict[str, torch.Tensor]:
        nll = bc_loss(self._actor, self._sample())
        self._nll_sum += nll.item()
        self._calls += 1
        return {"loss_bc": self._weight() * nll}

    def pop_nll(self) -> float:
        mean = self._nll_sum / max(self._calls, 1)
        self._nll_sum, self._calls = 0.0, 0
        return mean
