"""The DexVIP actor-critic: shapes, the paper's layers, the unit-variance policy, the shared encoder."""

from __future__ import annotations

import pytest
import torch
from agent_helpers import IMAGE, paper_model_cfg, random_obs
from tensordict.nn import AddStateIndependentNormalScale
from torch import nn
from torchrl.envs.utils import ExplorationType, set_exploration_type

from dexvip.agents.models import (
    ModelConfigError,
    MotorEncoder,
    VisualEncoder,
    collection_policy,
    encoder_rereads,
    make_actor_critic,
)


def find(module: nn.Module, kind: type) -> list[nn.Module]:
    return [m for m in module.modules() if isinstance(m, kind)]


@pytest.mark.parametrize("obs", ["state", "visual"])
@pytest.mark.parametrize("batch_size", [(4,), (2, 3)])
def test_output_shapes(obs, batch_size):
    torch.manual_seed(0)
    actor, critic = make_actor_critic(paper_model_cfg(), obs, action_dim=30, image_size=IMAGE)
    data = random_obs(batch_size, obs)
    out = actor(data.clone())
    assert out["action"].shape == (*batch_size, 30)
    assert out["loc"].shape == out["scale"].shape == (*batch_size, 30)
    assert out["action_log_prob"].shape == batch_size
    assert critic(data.clone())["state_value"].shape == (*batch_size, 1)
    # Intermediate embeddings stay inside the modules.
    for key in ("embedding", "motor_embedding", "visual_embedding"):
        assert key not in out.keys() and key not in critic(data.clone()).keys()


def test_paper_layer_shapes():
    actor, critic = make_actor_critic(paper_model_cfg(), "visual", action_dim=30, image_size=64)
    (visual,) = find(actor, VisualEncoder)
    convs = find(visual, nn.Conv2d)
    assert [c.kernel_size for c in convs] == [(8, 8), (4, 4), (3, 3)]
    assert [c.stride for c in convs] == [(4, 4), (2, 2), (1, 1)]
    assert [(c.in_channels, c.out_channels) for c in convs] == [(5, 32), (32, 64), (64, 32)]
    # 64 px -> 15 -> 6 -> 4: 32 * 4 * 4 features into the 512-D bottleneck.
    (bottleneck,) = find(visual.bottleneck, nn.Linear)
    assert (bottleneck.in_features, bottleneck.out_features) == (32 * 4 * 4, 512)
    assert isinstance(visual.bottleneck[-1], nn.ReLU)
    assert sum(isinstance(m, nn.ReLU) for m in visual.conv) == 3

    (motor,) = find(actor, MotorEncoder)
    layers = find(motor, nn.Linear)
    assert [(m.in_features, m.out_features) for m in layers] == [(30 + 30 + 200 + 21, 512), (512, 512)]
    assert sum(isinstance(m, nn.ReLU) for m in motor.mlp) == 2

    mean_head = [m for m in find(actor, nn.Linear) if m.out_features == 30]
    value_head = [m for m in find(critic, nn.Linear) if m.out_features == 1]
    assert [m.in_features for m in mean_head + value_head] == [512 + 512, 512 + 512]


def test_state_obs_drops_visual_encoder():
    actor, critic = make_actor_critic(paper_model_cfg(), "state")
    assert not find(actor, VisualEncoder) and not find(critic, VisualEncoder)
    assert set(actor.in_keys) == {"joint_pos", "joint_vel", "hand_aff_dist", "touch"}
    (mean_head,) = [m for m in find(actor, nn.Linear) if m.out_features == 30]
    assert mean_head.in_features == 512


def test_motor_inputs_can_add_the_actuator_targets_and_affordance_points():
    actor, critic = make_actor_critic(
        paper_model_cfg(motor_inputs=["joint_pos", "joint_vel", "hand_aff_dist", "touch", "ctrl_target", "aff_points"]),
        "state",
    )
    assert {"ctrl_target", "aff_points"} <= set(actor.in_keys) & set(critic.in_keys)
    first = find(actor, MotorEncoder)[0].mlp[0]
    assert first.in_features == 30 + 30 + 200 + 21 + 30 + 60
    obs = random_obs((3,), "state")
    out = actor(obs.clone())
    # The targets change the action: they are read.
    obs["ctrl_target"] += 5.0
    assert not torch.allclose(actor(obs)["loc"], out["loc"])
    with pytest.raises(ModelConfigError, match="motor_inputs"):
        make_actor_critic(paper_model_cfg(motor_inputs=["joint_pos", "qpos"]), "state")


def test_head_hidden_layers_per_head():
    actor, critic = make_actor_critic(paper_model_cfg(head_hidden=[64]), "state")
    encoder_layers = {id(m) for m in find(actor, MotorEncoder)[0].modules()}
    actor_head = [m for m in find(actor, nn.Linear) if id(m) not in encoder_layers]
    critic_head = [m for m in find(critic, nn.Linear) if id(m) not in encoder_layers]
    assert [(m.in_features, m.out_features) for m in actor_head] == [(512, 64), (64, 30)]
    assert [(m.in_features, m.out_features) for m in critic_head] == [(512, 64), (64, 1)]
    assert not {id(m) for m in actor_head} & {id(m) for m in critic_head}


def test_rgb_scaled_and_channels_stacked():
    torch.manual_seed(0)
    encoder = VisualEncoder([8, 8, 8], [8, 4, 3], [4, 2, 1], 16, IMAGE)
    data = random_obs((2,), "visual")
    images = torch.cat([data["rgb"].float() / 255.0, data["depth"], data["aff_map"]], dim=-3)
    expected = encoder.bottleneck(encoder.conv(images).flatten(1))
    torch.testing.assert_close(encoder(data["rgb"], data["depth"], data["aff_map"]), expected)


def test_unit_variance_gaussian_policy():
    torch.manual_seed(0)
    actor, _ = make_actor_critic(paper_model_cfg(learned_std=False), "state")
    data = random_obs((1,), "state").expand(20000).clone()
    out = actor(data)
    actions = out["action"]
    # Unsquashed: samples leave [-1, 1]; the env clips them.
    assert actions.abs().max() > 2
    torch.testing.assert_close(actions.std(0), torch.ones(30), atol=0.03, rtol=0)
    torch.testing.assert_close(actions.mean(0), out["loc"][0], atol=0.04, rtol=0)
    assert torch.equal(out["scale"], torch.ones_like(out["scale"]))
    names = [name for name, _ in actor.named_parameters()]
    assert not any("state_independent_scale" in name for name in names)
    with set_exploration_type(ExplorationType.DETERMINISTIC):
        deterministic = actor(random_obs((3,), "state"))
    assert torch.equal(deterministic["action"], deterministic["loc"])


def test_learned_std_is_a_trainable_parameter():
    torch.manual_seed(0)
    actor, _ = make_actor_critic(paper_model_cfg(learned_std=True, init_std=0.5), "state")
    (scale,) = find(actor, AddStateIndependentNormalScale)
    log_std = scale.state_independent_scale
    assert isinstance(log_std, nn.Parameter) and log_std.requires_grad and log_std.shape == (30,)
    assert any(p is log_std for p in actor.parameters())
    data = random_obs((20000,), "state")
    out = actor(data)
    torch.testing.assert_close(out["action"].std(0).detach(), torch.full((30,), 0.5), atol=0.02, rtol=0)
    few = out[:256]
    actor.get_dist(few).log_prob(few["action"].detach()).mean().backward()
    assert log_std.grad is not None and log_std.grad.abs().min() > 0


def test_encoder_shared_between_actor_and_critic():
    actor, critic = make_actor_critic(paper_model_cfg(), "visual")
    (actor_visual,), (critic_visual,) = find(actor, VisualEncoder), find(critic, VisualEncoder)
    assert actor_visual is critic_visual
    critic(random_obs((2,), "visual"))["state_value"].sum().backward()
    assert all(p.grad is not None and p.grad.abs().sum() > 0 for p in actor_visual.parameters())


def test_invalid_model_configs():
    with pytest.raises(ModelConfigError, match="too small"):
        make_actor_critic(paper_model_cfg(), "visual", image_size=32)
    actor, _ = make_actor_critic(paper_model_cfg(), "visual", image_size=72)
    with pytest.raises(ModelConfigError, match="72x72"):
        actor(random_obs((2,), "visual"))
    with pytest.raises(ModelConfigError, match="differ in length"):
        make_actor_critic(paper_model_cfg(cnn_strides=[4, 2]), "visual")
    with pytest.raises(ModelConfigError, match="obs"):
        make_actor_critic(paper_model_cfg(), "pixels")
    with pytest.raises(ModelConfigError, match="init_std"):
        make_actor_critic(paper_model_cfg(init_std=0.0), "state")


def test_bounded_mean_stays_inside_the_action_box():
    from tensordict import TensorDict

    actor, _ = make_actor_critic(paper_model_cfg(bounded_mean=True), "state")
    data = TensorDict(
        {"joint_pos": torch.randn(64, 30) * 100, "joint_vel": torch.randn(64, 30) * 100,
         "hand_aff_dist": torch.randn(64, 200) * 100, "touch": torch.ones(64, 21)},
        batch_size=[64],
    )
    with torch.no_grad():
        for layer in actor.modules():
            if isinstance(layer, torch.nn.Linear):
                layer.weight.fill_(1.0)
        loc = actor(data)["loc"]
    assert loc.abs().max() <= 1.0 and loc.abs().max() > 0.99


def test_collection_policy_samples_what_the_actor_samples():
    """The collectors' fused state policy: the actor's loc, scale, action and log-probability to the bit from
    the same RNG state; the same parameter objects; the actor itself for visual observations."""
    torch.manual_seed(0)
    actor, _ = make_actor_critic(paper_model_cfg(learned_std=True, init_std=0.5, bounded_mean=True), "state")
    policy = collection_policy(actor)
    assert [id(p) for p in policy.parameters()] == [id(p) for p in actor.parameters()]
    obs = random_obs((10,), "state")
    with torch.no_grad(), set_exploration_type(ExplorationType.RANDOM):
        torch.manual_seed(7)
        expected = actor(obs.clone())
        torch.manual_seed(7)
        got = policy(obs.clone())
        torch.manual_seed(8)
        other = policy(obs.clone())
    for key in ("loc", "scale", "action", "action_log_prob"):
        assert torch.equal(got[key], expected[key]), key
    assert not torch.equal(other["action"], got["action"])
    visual_actor, _ = make_actor_critic(paper_model_cfg(), "visual")
    assert collection_policy(visual_actor) is visual_actor


@pytest.mark.parametrize("obs", ["state", "visual"])
def test_true_state_critic_has_its_own_encoder_reading_the_mapped_keys(obs):
    torch.manual_seed(0)
    read_as = {"joint_pos": "true_joint_pos", "rgb": "true_rgb"}
    actor, critic = make_actor_critic(paper_model_cfg(), obs, critic_reads=read_as)
    assert not set(map(id, actor.parameters())) & set(map(id, critic.parameters()))
    expected = {"true_joint_pos", "joint_vel", "hand_aff_dist", "touch"} | ({"true_rgb", "depth", "aff_map"} if obs == "visual" else set())
    assert set(critic.in_keys) == expected
    assert "true_joint_pos" not in actor.in_keys and "joint_pos" in actor.in_keys
    # The value follows the true copy, not the observation the actor reads.
    data = random_obs((3,), obs)
    data["true_joint_pos"] = data["joint_pos"].clone()
    if obs == "visual":
        data["true_rgb"] = data["rgb"].clone()
    value = critic(data.clone())["state_value"]
    moved = data.clone()
    moved["joint_pos"] = moved["joint_pos"] + 1.0
    torch.testing.assert_close(critic(moved)["state_value"], value, rtol=0, atol=0)
    moved["true_joint_pos"] = moved["true_joint_pos"] + 1.0
    assert not torch.allclose(critic(moved)["state_value"], value)


@pytest.mark.parametrize("obs", ["state", "visual"])
def test_true_state_critic_can_run_the_actors_encoder_over_the_mapped_keys(obs):
    torch.manual_seed(0)
    read_as = {"joint_pos": "true_joint_pos", "rgb": "true_rgb"}
    actor, critic = make_actor_critic(paper_model_cfg(), obs, critic_reads=read_as, critic_shares_encoder=True)
    actor_params = set(map(id, actor.parameters()))
    # The encoder's parameters are the actor's; only the value head is the critic's own.
    assert len(set(map(id, critic.parameters())) - actor_params) == 2
    assert encoder_rereads(actor, critic) == {key: read_as[key] for key in read_as if key in actor.in_keys}
    assert "true_joint_pos" in critic.in_keys and "joint_pos" not in critic.in_keys
    data = random_obs((3,), obs)
    for key, copy in read_as.items():
        if key in data.keys():
            data[copy] = data[key].clone()
    _, paper_critic = make_actor_critic(paper_model_cfg(), obs)
    paper_critic.load_state_dict(critic.state_dict())
    # Where the copies equal the observations, the value is the paper critic's with the same parameters.
    assert torch.equal(critic(data.clone())["state_value"], paper_critic(data.clone())["state_value"])
    moved = data.clone()
    moved["true_joint_pos"] = moved["true_joint_pos"] + 1.0
    assert not torch.allclose(critic(moved)["state_value"], paper_critic(data.clone())["state_value"])
