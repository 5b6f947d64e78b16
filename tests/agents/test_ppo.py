"""PPO loss construction and the minibatch update."""

from __future__ import annotations

import math
from types import SimpleNamespace

import pytest
import torch
from agent_helpers import paper_model_cfg, paper_ppo_cfg, synthetic_rollout
from tensordict.nn import AddStateIndependentNormalScale
from torchrl.objectives import ClipPPOLoss
from torchrl.objectives.value import GAE

from dexvip.agents.models import MOTOR_SHAPES, make_actor_critic
from dexvip.agents.ppo import LOSS_TERMS, PPOConfigError, lr_after_update, make_ppo_loss, ppo_update, scheduled_lr

PAPER_LR = 5e-5
RETURNED = (
    "loss_objective", "loss_critic", "loss_entropy", "loss_total",
    "entropy", "kl_approx", "clip_fraction", "explained_variance", "grad_norm",
)


def make_agent(obs="state", seed=0, **model_overrides):
    torch.manual_seed(seed)
    actor, critic = make_actor_critic(paper_model_cfg(**model_overrides), obs)
    loss, advantage = make_ppo_loss(actor, critic, paper_ppo_cfg())
    return actor, critic, loss, advantage


def total_loss(loss, batch) -> float:
    with torch.no_grad():
        out = loss(batch.clone())
    return sum(out[term] for term in LOSS_TERMS).item()


def test_make_ppo_loss_settings():
    _, critic, loss, advantage = make_agent()
    assert loss.clip_epsilon.item() == pytest.approx(0.2)
    assert loss.entropy_coeff.item() == pytest.approx(1e-3)
    assert loss.critic_coeff.item() == pytest.approx(0.5)
    assert loss.loss_critic_type == "l2"
    assert loss.value_estimator is advantage
    assert advantage.gamma.item() == pytest.approx(0.99) and advantage.lmbda.item() == pytest.approx(0.95)
    assert advantage.value_network is critic


HUBER = lambda e: e**2 / 2 if e < 1 else e - 0.5  # noqa: E731


@pytest.mark.parametrize("critic_loss, per_sample", [("l2", lambda e: e**2), ("smooth_l1", HUBER)])
@pytest.mark.parametrize("error", [0.5, 10.0])
def test_critic_loss_is_the_configured_regression(critic_loss, per_sample, error):
    """critic_loss=l2 (the paper's) is the squared error to the value target; smooth_l1 is the Huber loss of
    threshold 1: quadratic within it, linear (error - 0.5) beyond. Both times critic_coeff."""
    torch.manual_seed(0)
    actor, critic = make_actor_critic(paper_model_cfg(), "state")
    loss, advantage = make_ppo_loss(actor, critic, paper_ppo_cfg(critic_loss=critic_loss))
    batch = synthetic_rollout(actor, "state")
    with torch.no_grad():
        advantage(batch)
        batch["value_target"] = critic(batch.clone())["state_value"] + error
        out = loss(batch)
    assert out["loss_critic"].item() == pytest.approx(0.5 * per_sample(error), rel=1e-4)


def test_the_linear_learning_rate_falls_from_lr_to_lr_over_iterations():
    """lr_schedule=linear: lr at the first update, proportionally less after each batch, lr / iterations at the
    last (a run of 4 batches of 100 frames); constant: lr throughout."""
    linear = [scheduled_lr(1e-4, "linear", frames, 400) for frames in (0, 100, 200, 300)]
    assert linear == pytest.approx([1e-4, 0.75e-4, 0.5e-4, 0.25e-4])
    assert [scheduled_lr(1e-4, "constant", frames, 400) for frames in (0, 300)] == [1e-4, 1e-4]
    with pytest.raises(PPOConfigError, match="lr_schedule"):
        scheduled_lr(1e-4, "cosine", 0, 400)


def test_the_adaptive_learning_rate_follows_the_updates_kl_below_the_configured_rate():
    """lr_schedule=adaptive: divided by the factor after an update of KL above twice the target, multiplied by it
    below half the target, unchanged between; never above the configured lr nor below lr_min. The other
    schedules leave the rate as it is."""
    ppo = SimpleNamespace(lr_schedule="adaptive", lr=1e-4, lr_kl_target=0.01, lr_factor=2.0, lr_min=3e-5)
    assert lr_after_update(ppo, 1e-4, 0.021) == pytest.approx(5e-5)
    assert lr_after_update(ppo, 5e-5, 0.021) == pytest.approx(3e-5)  # the floor
    assert lr_after_update(ppo, 5e-5, 0.02) == 5e-5
    assert lr_after_update(ppo, 5e-5, 0.005) == 5e-5
    assert lr_after_update(ppo, 4e-5, 0.0049) == pytest.approx(8e-5)
    assert lr_after_update(ppo, 8e-5, 0.0049) == pytest.approx(1e-4)  # the ceiling: the configured lr
    assert scheduled_lr(1e-4, "adaptive", 300, 400, current=5e-5) == 5e-5
    assert scheduled_lr(1e-4, "adaptive", 0, 400) == 1e-4
    assert scheduled_lr(1e-4, "adaptive", 0, 400, current=2e-4) == 1e-4  # a resume asking for a lower lr
    for schedule in ("constant", "linear"):
        assert lr_after_update(SimpleNamespace(**(vars(ppo) | {"lr_schedule": schedule})), 5e-5, 1.0) == 5e-5


def test_shared_encoder_parameters_counted_once():
    actor, critic, loss, _ = make_agent("visual")
    unique = {id(p) for p in actor.parameters()} | {id(p) for p in critic.parameters()}
    assert len(list(loss.parameters())) == len(unique)


@pytest.mark.parametrize("obs", ["state", "visual"])
def test_update_lowers_total_loss(obs):
    actor, _, loss, advantage = make_agent(obs)
    batch = synthetic_rollout(actor, obs)
    with torch.no_grad():
        advantage(batch)
    fixed = batch.clone()  # same advantages and value targets before and after
    before = total_loss(loss, fixed)
    optimizer = torch.optim.Adam(loss.parameters(), lr=PAPER_LR)
    ppo_update(loss, optimizer, batch, epochs=4, minibatch_size=8, max_grad_norm=0.5)
    assert total_loss(loss, fixed) < before - 0.1


def test_diagnostics_present_and_finite():
    actor, _, loss, _ = make_agent()
    batch = synthetic_rollout(actor, "state")
    optimizer = torch.optim.Adam(loss.parameters(), lr=PAPER_LR)
    stats = ppo_update(loss, optimizer, batch, epochs=2, minibatch_size=8, max_grad_norm=0.5)
    assert set(stats) == set(RETURNED)
    assert all(isinstance(v, float) and math.isfinite(v) for v in stats.values())
    assert stats["loss_total"] == pytest.approx(sum(stats[t] for t in LOSS_TERMS))
    assert 0 <= stats["clip_fraction"] <= 1 and stats["grad_norm"] > 0
    # 30-D unit-variance Gaussian: entropy 30 * 0.5 * log(2 pi e).
    assert stats["entropy"] == pytest.approx(15 * math.log(2 * math.pi * math.e), rel=1e-5)
    assert stats["loss_entropy"] == pytest.approx(-1e-3 * stats["entropy"], rel=1e-5)
    for key in ("advantage", "value_target", "state_value"):
        assert key in batch.keys()


def test_returned_values_are_minibatch_means():
    actor, _, loss, advantage = make_agent()
    batch = synthetic_rollout(actor, "state", envs=2, steps=8)
    params = list(loss.parameters())
    # lr = 0 keeps the parameters: each minibatch can be recomputed by hand.
    optimizer = torch.optim.Adam(params, lr=0.0)
    by_hand = batch.clone()
    with torch.no_grad():
        advantage(by_hand)
    torch.manual_seed(7)
    halves = torch.randperm(16).split(8)
    expected = {key: [] for key in RETURNED}
    for index in halves:
        out = loss(by_hand.reshape(-1)[index])
        total = sum(out[t] for t in LOSS_TERMS)
        loss.zero_grad()
        total.backward()
        expected["grad_norm"].append(torch.nn.utils.clip_grad_norm_(params, float("inf")).item())
        expected["loss_total"].append(total.item())
        for key in RETURNED[:3] + RETURNED[4:8]:
            expected[key].append(out[key].mean().item())
    assert expected["loss_critic"][0] != pytest.approx(expected["loss_critic"][1])

    torch.manual_seed(7)
    stats = ppo_update(loss, optimizer, batch, epochs=1, minibatch_size=8, max_grad_norm=0.5)
    for key, values in expected.items():
        assert stats[key] == pytest.approx(sum(values) / 2, rel=1e-5, abs=1e-7), key


def test_advantage_recomputed_every_epoch(monkeypatch):
    actor, _, loss, advantage = make_agent()
    calls = []
    forward = advantage.forward
    monkeypatch.setattr(advantage, "forward", lambda td, *a, **k: calls.append(1) or forward(td, *a, **k))
    optimizer = torch.optim.Adam(loss.parameters(), lr=PAPER_LR)
    ppo_update(loss, optimizer, synthetic_rollout(actor, "state"), epochs=3, minibatch_size=16, max_grad_norm=0.5)
    assert len(calls) == 3


def test_advantage_once_per_batch(monkeypatch):
    """advantage_per_epoch=False: GAE runs once, before the first epoch, and every epoch trains on those values."""
    actor, _, loss, advantage = make_agent()
    batch = synthetic_rollout(actor, "state")
    with torch.no_grad():
        loss.value_estimator(before := batch.clone())
    calls = []
    forward = advantage.forward
    monkeypatch.setattr(advantage, "forward", lambda td, *a, **k: calls.append(1) or forward(td, *a, **k))
    optimizer = torch.optim.Adam(loss.parameters(), lr=PAPER_LR)
    ppo_update(loss, optimizer, batch, epochs=3, minibatch_size=16, max_grad_norm=0.5, advantage_per_epoch=False)
    assert len(calls) == 1
    for key in ("advantage", "value_target"):
        assert torch.equal(batch[key], before[key]), key


def test_one_epoch_is_the_same_update_either_way():
    """With one epoch the two advantage schedules are the same computation: the same parameters, bit for bit."""
    params = []
    for per_epoch in (True, False):
        actor, _, loss, _ = make_agent(seed=5)
        batch = synthetic_rollout(actor, "state")
        optimizer = torch.optim.Adam(loss.parameters(), lr=PAPER_LR)
        torch.manual_seed(11)
        ppo_update(loss, optimizer, batch, epochs=1, minibatch_size=8, max_grad_norm=0.5,
                   advantage_per_epoch=per_epoch)
        params.append([p.detach().clone() for p in loss.parameters()])
    assert all(torch.equal(a, b) for a, b in zip(*params))


def test_update_deterministic_under_seed():
    def run():
        actor, _, loss, _ = make_agent(seed=3)
        batch = synthetic_rollout(actor, "state")
        optimizer = torch.optim.Adam(loss.parameters(), lr=PAPER_LR)
        stats = ppo_update(loss, optimizer, batch, epochs=2, minibatch_size=8, max_grad_norm=0.5)
        return stats, [p.detach().clone() for p in loss.parameters()]

    (stats_a, params_a), (stats_b, params_b) = run(), run()
    assert stats_a == stats_b
    assert all(torch.equal(a, b) for a, b in zip(params_a, params_b, strict=True))


@pytest.mark.parametrize("learned_std", [False, True])
def test_std_trained_only_when_learned(learned_std):
    actor, _, loss, _ = make_agent(learned_std=learned_std)
    (scale,) = [m for m in actor.modules() if isinstance(m, AddStateIndependentNormalScale)]
    initial = scale.state_independent_scale.detach().clone()
    optimizer = torch.optim.Adam(loss.parameters(), lr=1e-3)
    ppo_update(loss, optimizer, synthetic_rollout(actor, "state"), epochs=1, minibatch_size=8, max_grad_norm=0.5)
    changed = not torch.equal(scale.state_independent_scale.detach(), initial)
    assert changed == learned_std


def test_minibatch_size_must_divide_batch():
    actor, _, loss, _ = make_agent()
    optimizer = torch.optim.Adam(loss.parameters(), lr=PAPER_LR)
    with pytest.raises(PPOConfigError, match="divide"):
        ppo_update(loss, optimizer, synthetic_rollout(actor, "state"), epochs=1, minibatch_size=10, max_grad_norm=0.5)


@pytest.mark.parametrize("obs", ["state", "visual"])
def test_single_pass_loss_matches_two_network_loss(obs):
    """The loss that runs the shared encoder once per minibatch gives the losses and gradients of TorchRL's
    ClipPPOLoss over the whole actor and critic (which runs it twice), to float summation order."""
    actor, critic, loss, advantage = make_agent(obs)
    plain = ClipPPOLoss(
        actor, critic, clip_epsilon=0.2, entropy_coeff=1e-3, critic_coeff=0.5, loss_critic_type="l2",
        normalize_advantage=True,
    )
    batch = synthetic_rollout(actor, obs)
    with torch.no_grad():
        advantage(batch)
    gradients = []
    for module in (loss, plain):
        out = module(batch.clone())
        total = sum(out[term] for term in LOSS_TERMS)
        params = list(loss.parameters())
        gradients.append((total.detach(), torch.autograd.grad(total, params)))
    (total_single, grads_single), (total_plain, grads_plain) = gradients
    assert total_single.item() == pytest.approx(total_plain.item(), rel=1e-6, abs=1e-7)
    assert len(grads_single) == len(grads_plain)
    for single, two in zip(grads_single, grads_plain):
        assert torch.allclose(single, two, rtol=1e-5, atol=1e-7)
    assert any(g.abs().sum() > 0 for g in grads_single)
    assert "embedding" not in batch.keys()


def test_single_call_gae_matches_the_two_call_gae():
    """The GAE of ``make_ppo_loss`` (one critic call per row, episode ends inserted) gives the advantages and
    value targets of TorchRL's plain GAE (a call on the observations and one on the next ones), with
    episodes ending inside a row by truncation (a reset follows) and by termination."""
    actor, critic, loss, advantage = make_agent("state")
    batch = synthetic_rollout(actor, "state", envs=3, steps=24)
    truncated = torch.zeros(3, 24, 1, dtype=torch.bool)
    truncated[1, 5] = truncated[1, 11] = truncated[2, 17] = True
    batch["next", "truncated"] = truncated
    batch["next", "done"] = batch["next", "done"] | truncated
    # As a collector gives it: the observation at t + 1 is the next observation at t, but after an episode's end.
    done = batch["next", "done"].squeeze(-1)
    for key in MOTOR_SHAPES:
        following = batch["next", key][:, :-1]
        keep = ~done[:, :-1].reshape(3, 23, *([1] * (following.ndim - 2)))
        batch[key][:, 1:] = torch.where(keep, following, batch[key][:, 1:])
    plain = GAE(gamma=0.99, lmbda=0.95, value_network=critic, average_gae=False)
    with torch.no_grad():
        expected = plain(batch.clone())
        got = advantage(batch.clone())
    assert advantage.shifted and not plain.shifted
    assert got["shifted_valid"].all()
    for key in ("advantage", "value_target", "state_value"):
        torch.testing.assert_close(got[key], expected[key], rtol=1e-5, atol=1e-6)
    assert expected["advantage"].abs().sum() > 0


def test_true_state_critic_trains_both_networks_from_their_own_inputs():
    torch.manual_seed(0)
    actor, critic = make_actor_critic(paper_model_cfg(), "state", critic_reads={"joint_pos": "true_joint_pos"})
    loss, advantage = make_ppo_loss(actor, critic, paper_ppo_cfg())
    assert advantage.value_network is critic
    assert len(list(loss.parameters())) == len(list(actor.parameters())) + len(list(critic.parameters()))
    batch = synthetic_rollout(actor, "state")
    batch["true_joint_pos"] = torch.randn_like(batch["joint_pos"])
    batch["next", "true_joint_pos"] = torch.randn_like(batch["next", "joint_pos"])
    before = {name: p.detach().clone() for name, p in loss.named_parameters()}
    optimizer = torch.optim.Adam(loss.parameters(), lr=PAPER_LR)
    ppo_update(loss, optimizer, batch, epochs=1, minibatch_size=8, max_grad_norm=0.5)
    moved = {name for name, p in loss.named_parameters() if not torch.equal(p, before[name])}
    assert any(n.startswith("actor_network_params") for n in moved)
    assert any(n.startswith("critic_network_params") for n in moved)


def _true_state_agents(seed=0):
    """The paper's shared critic and the shared encoder over true copies, with the same initial parameters."""
    agents = []
    for reads in (None, {"joint_pos": "true_joint_pos", "hand_aff_dist": "true_hand_aff_dist"}):
        torch.manual_seed(seed)
        actor, critic = make_actor_critic(paper_model_cfg(), "state", critic_reads=reads, critic_shares_encoder=True)
        agents.append((actor, critic, *make_ppo_loss(actor, critic, paper_ppo_cfg())))
    return agents


def _with_true_copies(batch, shift=0.0):
    batch = batch.clone()
    for key in ("joint_pos", "hand_aff_dist"):
        for prefix in ((), ("next",)):
            batch[(*prefix, f"true_{key}")] = batch[(*prefix, key)] + shift
    return batch


def _updated(agent, batch, seed=1):
    actor, critic, loss, _ = agent
    optimizer = torch.optim.Adam(loss.parameters(), lr=PAPER_LR)
    torch.manual_seed(seed)
    stats = ppo_update(loss, optimizer, batch, epochs=2, minibatch_size=8, max_grad_norm=0.5)
    return stats, [p.detach().clone() for p in actor.parameters()] + [p.detach().clone() for p in critic.module[-1].parameters()]


def test_shared_encoder_over_true_copies_is_the_paper_update_when_the_copies_are_the_observations():
    paper, rereading = _true_state_agents()
    assert len(list(rereading[2].parameters())) == len(list(paper[2].parameters()))
    batch = synthetic_rollout(paper[0], "state")
    paper_stats, paper_params = _updated(paper, batch.clone())
    stats, params = _updated(rereading, _with_true_copies(batch))
    assert stats == paper_stats
    assert all(torch.equal(a, b) for a, b in zip(params, paper_params))


def test_shared_encoder_over_true_copies_learns_the_value_from_the_copies():
    paper, rereading = _true_state_agents()
    batch = synthetic_rollout(paper[0], "state")
    noisy = _with_true_copies(batch, shift=0.5)
    rereading[3](noisy)  # GAE with the critic over the copies
    flat = noisy.reshape(-1)[:8]
    actor, critic, loss, _ = rereading
    out = loss.critic_network(loss.actor_network(flat.clone()))
    expected = critic(flat.clone())["state_value"]  # the encoder's own pass over the true copies
    assert torch.equal(out["state_value"], expected)
    with torch.no_grad():
        paper_value = paper[1](flat.clone())["state_value"]
    assert not torch.allclose(expected, paper_value)
    # The critic loss reaches the shared encoder through the copies: its gradient differs from the one the
    # observations would give.
    grads = []
    for data in (noisy, _with_true_copies(batch)):
        rereading[3](data)
        loss.zero_grad()
        loss(data.reshape(-1)[:8].clone())["loss_critic"].backward()
        grads.append(next(iter(actor.parameters())).grad.clone())
    assert grads[0].abs().sum() > 0 and not torch.allclose(grads[0], grads[1])


def test_max_kl_beyond_every_divergence_is_the_paper_update():
    plain, bounded = make_agent(), make_agent()
    batch = synthetic_rollout(plain[0], "state")
    optimizers = [torch.optim.Adam(agent[2].parameters(), lr=PAPER_LR) for agent in (plain, bounded)]
    torch.manual_seed(1)
    plain_stats = ppo_update(plain[2], optimizers[0], batch.clone(), epochs=2, minibatch_size=8, max_grad_norm=0.5)
    torch.manual_seed(1)
    stats = ppo_update(bounded[2], optimizers[1], batch.clone(), epochs=2, minibatch_size=8, max_grad_norm=0.5,
                       max_kl=1e6)
    assert stats.pop("update_fraction") == 1.0
    assert stats == plain_stats
    assert all(torch.equal(a, b) for a, b in zip(plain[2].parameters(), bounded[2].parameters()))


def test_max_kl_ends_the_update_before_the_step_that_would_exceed_it():
    """A bound below every divergence after the first step: the update is its first minibatch's step alone, taken
    by hand here with the same shuffle."""
    bounded, by_hand = make_agent(), make_agent()
    batch = synthetic_rollout(bounded[0], "state")
    frames = batch.numel()
    lr = 1e-3  # a step large enough that the second minibatch's divergence is far above the bound
    torch.manual_seed(1)
    stats = ppo_update(bounded[2], torch.optim.Adam(bounded[2].parameters(), lr=lr), batch.clone(), epochs=2,
                       minibatch_size=8, max_grad_norm=0.5, max_kl=1e-9)
    assert stats["update_fraction"] == 1 / (2 * frames // 8)

    _, _, loss, advantage = by_hand
    data = batch.clone()
    with torch.no_grad():
        advantage(data)
    optimizer = torch.optim.Adam(loss.parameters(), lr=lr)
    torch.manual_seed(1)
    first = torch.randperm(frames).split(8)[0]
    out = loss(data.reshape(-1)[first])
    optimizer.zero_grad()
    sum(out[term] for term in LOSS_TERMS).backward()
    torch.nn.utils.clip_grad_norm_(list(loss.parameters()), 0.5)
    optimizer.step()
    assert stats["loss_critic"] == pytest.approx(out["loss_critic"].item(), rel=1e-6)
    assert all(torch.allclose(a, b, rtol=1e-6, atol=1e-8) for a, b in zip(bounded[2].parameters(), loss.parameters()))
    untouched = make_agent()[2]
    assert not all(torch.equal(a, b) for a, b in zip(untouched.parameters(), loss.parameters()))
