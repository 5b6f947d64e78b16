"""The TorchRL view of the world: specs, seeding, per-term rewards, physics blow-ups."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from torchrl.envs.utils import check_env_specs

from dexvip.envs.factory import make_base_env, make_env, true_state_keys
from tests.conftest import compose_config


@pytest.fixture(scope="module")
def cfg():
    return compose_config("experiment=smoke", "reward=full", "objects=quick")


def _rollout(env, actions):
    td = env.reset()
    frames = []
    for action in actions:
        td["action"] = action
        td = env.step(td)
        frames.append(td["next"].clone())
        td = td["next"]
    return torch.stack(frames)


@pytest.mark.slow
def test_specs_of_the_base_env_and_the_noisy_normalised_env(cfg):
    check_env_specs(make_base_env(cfg, 3, seed=0))
    check_env_specs(make_env(compose_config("experiment=smoke", "noise=heavy"), 2, seed=0, normalize=True))


@pytest.mark.slow
def test_same_seed_same_rollout_other_seed_other_rollout(cfg):
    actions = torch.rand(30, 3, 30, generator=torch.Generator().manual_seed(0)) * 2 - 1
    first = _rollout(make_base_env(cfg, 3, seed=5), actions)
    again = _rollout(make_base_env(cfg, 3, seed=5), actions)
    other = _rollout(make_base_env(cfg, 3, seed=6), actions)
    assert torch.equal(first["joint_pos"], again["joint_pos"])
    assert torch.equal(first["reward"], again["reward"])
    assert torch.equal(first["episode_yaw_rad"], again["episode_yaw_rad"])
    assert not torch.equal(first["episode_yaw_rad"], other["episode_yaw_rad"])
    # The worlds of one batch differ from each other too.
    assert len(set(first["episode_yaw_rad"][0].flatten().tolist())) == 3


def test_reward_is_the_weighted_sum_of_its_logged_terms(cfg):
    env = make_base_env(cfg, 2, seed=0)
    td = _rollout(env, torch.zeros(5, 2, 30))
    terms = td["reward_terms"]
    assert set(terms.keys()) == {"succ", "aff", "touch", "pose"}
    weights = cfg.reward
    total = sum(getattr(weights, name) * terms[name] for name in terms.keys())
    torch.testing.assert_close(td["reward"], total)
    assert (terms["aff"] < 0).all(), "the open hand starts away from the affordance region"


def test_episode_object_and_yaw_can_be_chosen_for_the_next_reset(cfg):
    env = make_env(cfg, 2, seed=0, normalize=True)
    env.base_env.select_next_episodes([2, None], [0.5, 1.0])
    td = env.reset()
    assert td["object_index"][0].item() == 2
    torch.testing.assert_close(td["episode_yaw_rad"].flatten(), torch.tensor([0.5, 1.0]))
    # Only the next reset: the one after samples again.
    yaws = {round(env.reset()["episode_yaw_rad"][0].item(), 6) for _ in range(3)}
    assert 0.5 not in yaws


def test_a_physics_blow_up_truncates_the_episode_and_is_flagged(cfg):
    env = make_base_env(cfg, 2, seed=0)
    td = env.reset()
    env.composer_envs[0].physics.data.qvel[:] = np.nan
    td["action"] = torch.zeros(2, 30)
    out = env.step(td)["next"]
    assert out["diverged"].flatten().tolist() == [True, False]
    assert out["truncated"].flatten().tolist() == [True, False]
    assert out["terminated"].flatten().tolist() == [False, False]
    assert out["reward"][0].item() == 0.0
    assert torch.isfinite(out["joint_vel"]).all()
    # The next reset starts a clean episode in the blown-up world.
    again = env.reset(out.set("_reset", out["done"]))
    assert not again["diverged"].any() and torch.isfinite(again["joint_pos"]).all()


def test_an_object_forced_through_the_table_ends_that_episode_only(cfg, caplog):
    env = make_base_env(cfg, 2, seed=0)
    td = env.reset()
    world = env.composer_envs[1]
    # The task's fall-through check sees the object below the table top within its footprint.
    joint = world.physics.bind(world.task.objects._free_joint())  # noqa: SLF001
    joint.qpos[2] = -0.3
    td["action"] = torch.zeros(2, 30)
    with caplog.at_level("WARNING"):
        out = env.step(td)["next"]
    assert out["diverged"].flatten().tolist() == [False, True]
    assert out["done"].flatten().tolist() == [False, True]
    assert out["reward"][1].item() == 0.0
    assert "fell through the table" in caplog.text and world.task.quantities.object_name in caplog.text
    again = env.reset(out.set("_reset", out["done"]))
    assert not again["diverged"].any()
    assert again["object_index"].shape == (2, 1)


@pytest.mark.parametrize("overrides, copied", [
    (["noise=heavy"], ["joint_pos", "joint_vel", "aff_points", "hand_aff_dist"]),
    (["noise=heavy", "obs=visual"], ["joint_pos", "joint_vel", "aff_points", "hand_aff_dist", "rgb"]),
    (["noise=heavy", "noise.tracking_std=0", "noise.freeze_prob=0"], ["joint_pos", "joint_vel"]),
    (["noise=heavy", "noise.proprio_std=0", "noise.tracking_std=0"], ["aff_points", "hand_aff_dist"]),
    (["noise=heavy", "noise.proprio_std=0", "noise.tracking_std=0", "noise.freeze_prob=0"], []),
    (["noise=none"], []),
    (["noise=heavy", "critic=paper"], []),
])
def test_a_true_state_critic_gets_copies_of_the_observations_the_configured_noise_changes(overrides, copied):
    cfg = compose_config("experiment=quickstart", *overrides)
    assert true_state_keys(cfg) == copied
    if "obs=visual" not in overrides:
        observation = make_env(cfg, 1, seed=0, normalize=False).reset()
        assert sorted(k for k in observation.keys() if k.startswith("true_")) == sorted(f"true_{k}" for k in copied)


def test_sensing_noise_leaves_the_world_the_reward_and_the_true_state_copies_untouched():
    """Proprioceptive and tracking noise (no actuation noise, so the worlds move alike): the rewards and the
    ``true_<key>`` copies equal the noise-free env's, bit for bit; the observations differ by the configured
    scales."""
    actions = torch.rand(40, 2, 30, generator=torch.Generator().manual_seed(0)) * 2 - 1
    clean = _rollout(make_env(compose_config("experiment=smoke"), 2, seed=3, normalize=False), actions)
    noisy_cfg = compose_config(
        "experiment=smoke", "noise=heavy", "noise.action_std=0", "noise.freeze_prob=0",
        "agent.model.critic_inputs=true_state",
    )
    noisy = _rollout(make_env(noisy_cfg, 2, seed=3, normalize=False), actions)
    assert torch.equal(noisy["reward"], clean["reward"])
    for key in ("joint_pos", "joint_vel", "aff_points", "hand_aff_dist"):
        assert torch.equal(noisy[f"true_{key}"], clean[key]), key
    for key, std in (("joint_pos", noisy_cfg.noise.proprio_std), ("joint_vel", noisy_cfg.noise.proprio_std),
                     ("aff_points", noisy_cfg.noise.tracking_std)):
        assert (noisy[key] - clean[key]).std().item() == pytest.approx(std, rel=0.1), key
    assert not torch.equal(noisy["hand_aff_dist"], clean["hand_aff_dist"])
