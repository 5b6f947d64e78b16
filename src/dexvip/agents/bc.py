"""Behaviour cloning on demonstrations: DAPG's two phases (Rajeswaran et al., RSS 2018) and the BC baseline.

DAPG first clones the demonstrations (a few epochs of supervised learning of the mean action), then runs policy gradient with an
augmented term on the demonstration state–action pairs weighted ``w = λ0 · λ1^k · max A``: ``k`` the DAPG
iteration, ``max A`` the largest advantage of the iteration's own samples, so the demonstrations weigh as much
as the best action the policy found, and less at every iteration. Here the term is the mean negative
log-likelihood of the demonstrated actions under the current policy (the policy-gradient form of DAPG's
``∇ log π(a|s) w`` over the demonstrations), on observations normalised with the training env's statistics.
"""

from __future__ import annotations

from collections.abc import Callable

import torch
from tensordict import TensorDictBase
from tensordict.nn import AddStateIndependentNormalScale
from torchrl.modules import ProbabilisticActor


def dapg_weight(initial: float, decay: float, frames: int, iteration_frames: int, max_advantage: float) -> float:
    """``λ0 · λ1^k · max A`` with ``k = frames // iteration_frames``: the weight of the behaviour-cloning term
    after ``frames`` collected frames, DAPG's iteration being ``iteration_frames`` of them."""
    return initial * decay ** (frames // iteration_frames) * max_advantage


def bc_loss(actor: ProbabilisticActor, demos: TensorDictBase) -> torch.Tensor:
    """Mean negative log-likelihood of ``demos["action"]`` under ``actor`` given the demos' observations."""
    distribution = actor.get_dist(demos.clone(False))
    return -distribution.log_prob(demos["action"]).mean()


def max_advantage(batch: TensorDictBase, standardized: bool) -> float:
    """The largest advantage of ``batch`` (``"advantage"``, written by GAE), standardised over the batch when the
    policy-gradient term sees it standardised, so that DAPG's weight and that term share a scale."""
    advantage = batch["advantage"]
    if standardized:
        advantage = (advantage - advantage.mean()) / advantage.std().clamp_min(1e-8)
    return float(advantage.max())


def bc_mean_squared_error(actor: ProbabilisticActor, demos: TensorDictBase) -> torch.Tensor:
    """Mean squared error of the policy's mean action against ``demos["action"]``."""
    return (actor.get_dist(demos.clone(False)).mean - demos["action"]).pow(2).mean()


def set_std_to(actor: ProbabilisticActor, std: torch.Tensor) -> bool:
    """Set a learned state-independent standard deviation (``AddStateIndependentNormalScale``, exp mapping) to
    ``std`` per action dimension; False (nothing changed) for a fixed one."""
    for module in actor.modules():
        parameter = getattr(module, "state_independent_scale", None)
        if isinstance(module, AddStateIndependentNormalScale) and isinstance(parameter, torch.nn.Parameter):
            with torch.no_grad():
                parameter.copy_(std.clamp_min(MIN_STD).log().reshape(parameter.shape))
            return True
    return False


# A dimension the demonstrations never vary would get a zero std, and its log-std -inf.
MIN_STD = 1e-3


def pretrain(
    actor: ProbabilisticActor,
    sample_epoch: Callable[[int], list[TensorDictBase]],
    actions: torch.Tensor | None,
    epochs: int,
    batch_size: int,
    lr: float,
) -> list[float]:
    """DAPG's behaviour-cloning phase as published (hand_dapg's job script: mjrl's BC with the mean squared
    error): ``epochs`` passes over the demonstrations in shuffled minibatches of ``batch_size``
    (``sample_epoch(batch_size)`` returns one epoch's), one Adam step of rate ``lr`` on each minibatch's squared
    error of the policy's mean, with an optimiser of its own (the RL phase's starts afresh); then, given the
    demonstrated ``actions``, a learned standard deviation is set to theirs per dimension (mjrl's
    ``set_variance_with_data``), so the RL phase explores as widely as the demonstrations vary (None: the std is
    left as it is). Returns each epoch's mean squared error."""
    optimizer = torch.optim.Adam(actor.parameters(), lr=lr)
    history = []
    for _ in range(epochs):
        total, count = 0.0, 0
        for minibatch in sample_epoch(batch_size):
            error = bc_mean_squared_error(actor, minibatch)
            optimizer.zero_grad()
            error.backward()
            optimizer.step()
            total += error.item()
            count += 1
        history.append(total / max(count, 1))
    if actions is not None:
        set_std_to(actor, actions.std(dim=0))
    return history


class BehaviourCloningTerm:
    """DAPG's augmented term for ``ppo_update``: called with the epoch's batch (advantages written), it returns
    ``weight(max A) * bc_loss`` on a fresh demo minibatch (``loss_bc``, what is minimised) and keeps the mean
    unweighted negative log-likelihood and weight since the last ``pop_stats()``."""

    def __init__(
        self,
        actor: ProbabilisticActor,
        sample_demos: Callable[[], TensorDictBase],
        weight: Callable[[float], float],
        standardized_advantage: bool,
    ):
        self._actor = actor
        self._sample = sample_demos
        self._weight = weight
        self._standardized = standardized_advantage
        self._nll_sum = 0.0
        self._weight_sum = 0.0
        self._calls = 0

    def __call__(self, batch: TensorDictBase) -> dict[str, torch.Tensor]:
        weight = self._weight(max_advantage(batch, self._standardized))
        nll = bc_loss(self._actor, self._sample())
        self._nll_sum += nll.item()
        self._weight_sum += weight
        self._calls += 1
        return {"loss_bc": weight * nll}

    def pop_stats(self) -> dict[str, float]:
        """``bc_nll`` (whether imitation holds) and ``bc_weight`` (the term's mean weight) since the last call."""
        calls = max(self._calls, 1)
        stats = {"bc_nll": self._nll_sum / calls, "bc_weight": self._weight_sum / calls}
        self._nll_sum, self._weight_sum, self._calls = 0.0, 0.0, 0
        return stats
