"""DAPG's pieces: the augmented term's weight, behaviour-cloning pre-training, the term inside a PPO update."""

from __future__ import annotations

import pytest
import torch
from agent_helpers import paper_model_cfg, paper_ppo_cfg, random_obs, synthetic_rollout
from tensordict import TensorDict

from dexvip.agents.bc import (
    BehaviourCloningTerm,
    bc_loss,
    bc_mean_squared_error,
    dapg_weight,
    max_advantage,
    pretrain,
)
from dexvip.agents.models import make_actor_critic
from dexvip.agents.ppo import make_ppo_loss, ppo_update


def test_the_weight_is_lambda0_times_lambda1_to_the_dapg_iteration_times_the_largest_advantage():
    # k counts 40,000-frame DAPG iterations, not PPO batches: frames 0-39,999 are iteration 0.
    assert dapg_weight(0.01, 0.95, 0, 40_000, 3.0) == pytest.approx(0.03)
    assert dapg_weight(0.01, 0.95, 39_999, 40_000, 3.0) == pytest.approx(0.03)
    assert dapg_weight(0.01, 0.95, 40_000, 40_000, 3.0) == pytest.approx(0.01 * 0.95 * 3.0)
    assert dapg_weight(0.01, 0.95, 1_000_000, 40_000, 2.0) == pytest.approx(0.01 * 0.95**25 * 2.0)


def test_the_largest_advantage_is_taken_on_the_scale_the_policy_gradient_sees():
    batch = TensorDict({"advantage": torch.tensor([[1.0], [2.0], [3.0], [10.0]])}, batch_size=[4])
    assert max_advantage(batch, standardized=False) == pytest.approx(10.0)
    a = batch["advantage"]
    assert max_advantage(batch, standardized=True) == pytest.approx(float((10.0 - a.mean()) / a.std()))


def _demos(actor, n=256, seed=0):
    """Observations with actions from a fixed linear map of them (what an expert's would be to a clone)."""
    generator = torch.Generator().manual_seed(seed)
    frames = random_obs([n], "state")
    actions = torch.tanh(frames["joint_pos"][:, :30] * 0.8 + 0.1 * torch.randn(n, 30, generator=generator))
    frames["action"] = actions
    return frames


def test_pretraining_fits_the_mean_action_and_sets_the_std_to_the_demonstrations():
    torch.manual_seed(0)
    actor, _ = make_actor_critic(paper_model_cfg(learned_std=True, init_std=0.5, bounded_mean=True), "state")
    demos = _demos(actor)
    before = bc_mean_squared_error(actor, demos).item()
    order = torch.Generator().manual_seed(1)
    seen = []

    def epoch(size):
        index = torch.randperm(len(demos), generator=order).split(size)
        seen.append(sum(len(i) for i in index))
        return [demos[i] for i in index]

    history = pretrain(actor, epoch, demos["action"], epochs=5, batch_size=32, lr=1e-3)
    assert seen == [256] * 5 and len(history) == 5
    assert history[-1] < history[0] and bc_mean_squared_error(actor, demos).item() < 0.5 * before
    scale = actor.get_dist(demos[:4].clone(False)).stddev[0]
    assert torch.allclose(scale, demos["action"].std(dim=0), rtol=1e-5)


def test_a_fixed_std_or_one_not_asked_to_follow_the_demonstrations_is_left_as_it_is():
    torch.manual_seed(0)
    for model, actions, std in ((paper_model_cfg(), True, 1.0), (paper_model_cfg(learned_std=True, init_std=0.5), False, 0.5)):
        actor, _ = make_actor_critic(model, "state")
        demos = _demos(actor)
        pretrain(actor, lambda size, d=demos: [d], demos["action"] if actions else None, epochs=1, batch_size=256,
                 lr=1e-3)
        assert torch.allclose(actor.get_dist(demos[:2].clone(False)).stddev, torch.full((2, 30), std))


@pytest.mark.slow
def test_the_term_in_a_ppo_update_pulls_the_policy_to_the_demonstrations_in_proportion_to_its_weight():
    def run(initial):
        torch.manual_seed(0)
        actor, critic = make_actor_critic(paper_model_cfg(), "state")
        loss, _ = make_ppo_loss(actor, critic, paper_ppo_cfg())
        batch = synthetic_rollout(actor, "state")
        demos = _demos(actor)
        term = BehaviourCloningTerm(actor, lambda: demos[:32], lambda a: dapg_weight(initial, 0.95, 0, 40_000, a),
                                    standardized_advantage=True)
        optimizer = torch.optim.Adam(loss.parameters(), lr=1e-3)
        stats = ppo_update(loss, optimizer, batch, epochs=4, minibatch_size=8, max_grad_norm=0.5, auxiliary=term)
        return bc_loss(actor, demos).item(), stats, term.pop_stats()

    without, _, _ = run(0.0)
    with_term, stats, term_stats = run(1.0)
    heavier, _, _ = run(3.0)
    # (the gradient norm is clipped, so the pull grows less than the weight)
    assert heavier < with_term < without - 0.5
    assert term_stats["bc_weight"] > 0 and "loss_bc" in stats
    # The weight is the batch's largest standardised advantage (lambda1^0 = 1): a few standard deviations.
    assert 1.0 < term_stats["bc_weight"] < 10.0
