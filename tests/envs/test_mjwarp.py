"""env.backend=mjwarp against the composer world it loads, on Warp's CPU device.

The first MJWarp step of a process compiles Warp's kernels (minutes on a CPU, cached in ~/.cache/warp after),
so every test that builds MJWarp worlds is slow; without the ``gpu`` extra they are skipped.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import torch
from omegaconf import OmegaConf
from torchrl.envs.utils import check_env_specs

from dexvip.envs.factory import make_base_env, make_reward
from dexvip.errors import UserError
from dexvip.sim.batch import BatchQuantities
from dexvip.sim.grasp_success import grasp_success
from dexvip.sim.oracle import OracleParams, OraclePolicy
from dexvip.sim.world import load_assets, make_world
from tests.conftest import compose_config

# Composer (MuJoCo, float64) and MJWarp (float32, its own collision code) part slowly once in contact. Over the
# oracle's episodes of objects=quick at YAW the arm's joints stayed within 0.0011 (m or rad), the hand's within
# 0.17 rad (a fingertip pressed on the object settles at another angle), the object within 3.7 mm and 2.3 deg.
ARM_TOLERANCE = 0.005  # m (slides) or rad (hinges)
HAND_TOLERANCE = 0.3  # rad
OBJECT_TOLERANCE = 0.01  # m
OBJECT_ROTATION_TOLERANCE = np.radians(5.0)
# Contact flags flicker where a contact is at the edge of detection: steps allowed to differ per episode.
FLAG_STEPS_TOLERANCE = 5
YAW = 0.6  # rad
# Seconds for the module's oracle episodes (its planning trials in composer, then MJWarp's replay on the CPU):
# about 6 minutes on 2 busy cores, past the suite's 600 s per test.
ORACLE_EPISODES_TIMEOUT = 1800


def _config(*overrides):
    return compose_config("experiment=quickstart", "env.physics.noslip_iterations=0", "env.backend=mjwarp",
                          "reward=full", "reward.com=0.1", *overrides)


@pytest.fixture(scope="module")
def cfg():
    return _config()


@pytest.fixture(scope="module")
def mjwarp():
    return pytest.importorskip("mujoco_warp")


@pytest.fixture(scope="module")
def episodes(cfg, mjwarp):
    """The oracle's episode on each object of the set at ``YAW`` in composer, and the same actions replayed in
    MJWarp (one world per object): per step, composer's quantities and qpos, MJWarp's quantities."""
    from dexvip.sim.warp_world import WarpSizes, WarpWorlds

    assets = load_assets(cfg.objects)
    composer = make_world(cfg.env, cfg.obs, assets, seed=0)
    oracle = OraclePolicy(composer.task, OracleParams())
    recorded = []
    for index in range(len(assets)):
        composer.task.select_next_episode(index, YAW)
        timestep = composer.reset()
        steps, actions = [], []
        while not timestep.last():
            actions.append(oracle(composer.physics))
            timestep = composer.step(actions[-1])
            steps.append(dataclasses.replace(composer.task.quantities))
        recorded.append((np.array(actions), steps))
    warp = WarpWorlds(make_world(cfg.env, cfg.obs, assets, seed=0), len(assets), "cpu",
                      WarpSizes(cfg.env.mjwarp.contacts_per_world, cfg.env.mjwarp.constraints_per_world))
    warp.reset(torch.ones(len(assets), dtype=torch.bool), torch.arange(len(assets)),
               torch.full((len(assets),), YAW, dtype=torch.float64))
    warped = []
    for t in range(len(recorded[0][1])):
        warp.step(np.stack([actions[t] for actions, _ in recorded]))
        q = warp.quantities()
        warped.append({k: v.clone() if isinstance(v, torch.Tensor) else v for k, v in vars(q).items()})
    return assets, recorded, warped


@pytest.mark.slow
@pytest.mark.timeout(ORACLE_EPISODES_TIMEOUT)
def test_mjwarp_follows_composer_over_the_oracle_episodes(episodes):
    assets, recorded, warped = episodes
    for index, (_, steps) in enumerate(recorded):
        joints = np.array([q.joint_pos for q in steps])
        pos = np.array([q.object_pos for q in steps])
        warp_joints = torch.stack([w["joint_pos"][index] for w in warped]).numpy()
        warp_pos = torch.stack([w["object_pos"][index] for w in warped]).numpy()
        quat = np.array([q.object_quat for q in steps])
        warp_quat = torch.stack([w["object_quat"][index] for w in warped]).numpy()
        name = assets[index].name
        assert np.abs(warp_joints - joints)[:, :6].max() < ARM_TOLERANCE, name
        assert np.abs(warp_joints - joints)[:, 6:].max() < HAND_TOLERANCE, name
        assert np.linalg.norm(warp_pos - pos, axis=1).max() < OBJECT_TOLERANCE, name
        rotation = 2 * np.arccos(np.clip(np.abs((warp_quat * quat).sum(axis=1)), 0.0, 1.0))
        assert rotation.max() < OBJECT_ROTATION_TOLERANCE, name
        # The oracle lifted it: the comparison covers the contacts of a grasp.
        assert pos[-1, 2] - pos[0, 2] > 0.03, name


@pytest.mark.slow
@pytest.mark.timeout(ORACLE_EPISODES_TIMEOUT)
def test_reward_terms_and_success_agree_on_the_oracle_episodes(cfg, episodes):
    assets, recorded, warped = episodes
    reward = make_reward(cfg, [a.name for a in assets])
    names = tuple(a.name for a in assets)
    window = cfg.eval.success_window
    lifted_any = False
    for index, (_, steps) in enumerate(recorded):
        composer_terms = [reward(q)[1] for q in steps]
        warp_steps = [BatchQuantities(**{k: v[index : index + 1] if isinstance(v, torch.Tensor) else v
                                         for k, v in w.items()}) for w in warped]
        warp_terms = [reward.batched(b)[1] for b in warp_steps]
        for name in reward.term_names:
            ours = np.array([float(t[name][0]) for t in warp_terms])
            theirs = np.array([t[name] for t in composer_terms])
            # Continuous terms follow the poses (tolerances above); gated ones may flip at a flickering step.
            off = ~np.isclose(ours, theirs, rtol=0.05, atol=0.02)
            assert off.sum() <= FLAG_STEPS_TOLERANCE, (assets[index].name, name, ours[off], theirs[off])
        grasped = np.array([q.grasped for q in steps])
        warp_grasped = np.array([bool(b.grasped[0]) for b in warp_steps])
        assert (grasped != warp_grasped).sum() <= FLAG_STEPS_TOLERANCE, assets[index].name
        # The episode's success (the project's rule, on flags of no divergence) is the same.
        success = grasp_success(grasped, np.zeros_like(grasped), window)
        assert success == grasp_success(warp_grasped, np.zeros_like(warp_grasped), window), assets[index].name
        lifted_any |= success
        # A batch of composer's own quantities gives every step the value it gets alone.
        batch = BatchQuantities.from_steps(steps, names)
        total, terms = reward.batched(batch)
        for name in reward.term_names:
            np.testing.assert_allclose(terms[name].numpy(), [t[name] for t in composer_terms], rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(total.numpy(), [reward(q)[0] for q in steps], rtol=1e-9, atol=1e-12)
    assert lifted_any, "the oracle must succeed on some object for the success flags to be compared"


@pytest.mark.slow
def test_specs_seeding_and_rewards_of_the_mjwarp_env(cfg, mjwarp):
    env = make_base_env(cfg, 3, seed=0)
    check_env_specs(env)
    assert set(env.reset().keys()) == set(make_base_env(_config("env.backend=composer"), 3, seed=0).reset().keys())
    env.set_seed(0)
    yaws = env.reset()["episode_yaw_rad"]
    env.set_seed(0)
    assert torch.equal(env.reset()["episode_yaw_rad"], yaws)
    env.set_seed(1)
    assert not torch.equal(env.reset()["episode_yaw_rad"], yaws)
    assert len(set(yaws.flatten().tolist())) == 3
    td = env.rollout(3, break_when_any_done=False)
    terms = td["next", "reward_terms"]
    total = sum(getattr(cfg.reward, name) * terms[name] for name in terms.keys())
    torch.testing.assert_close(td["next", "reward"], total)


@pytest.mark.slow
def test_reset_of_one_world_leaves_the_others(cfg, mjwarp):
    actions = torch.rand(6, 3, 30, generator=torch.Generator().manual_seed(0)) * 2 - 1
    envs = [make_base_env(cfg, 3, seed=1) for _ in range(2)]
    tds = [env.reset() for env in envs]
    for t in range(3):
        tds = [env.step(td.set("action", actions[t]))["next"] for env, td in zip(envs, tds)]
    world = envs[0].warp_worlds
    before = world.qpos.clone(), world.qvel.clone()
    reset = tds[0].clone().set("_reset", torch.tensor([[False], [True], [False]]))
    observed = tds[0].clone()
    tds[0] = envs[0].reset(reset)
    for key in ("joint_pos", "joint_vel", "touch", "hand_aff_dist", "ctrl_target"):
        assert torch.equal(tds[0][key][[0, 2]], observed[key][[0, 2]]), key
    assert torch.equal(world.qpos[[0, 2]], before[0][[0, 2]])
    assert torch.equal(world.qvel[[0, 2]], before[1][[0, 2]])
    assert not torch.equal(world.qpos[1], before[0][1])
    assert (world.qvel[1] == 0).all()
    for t in range(3, 6):
        tds = [env.step(td.set("action", actions[t]))["next"] for env, td in zip(envs, tds)]
    # The worlds not reset went on exactly as those of the env that reset none.
    torch.testing.assert_close(tds[0]["joint_pos"][[0, 2]], tds[1]["joint_pos"][[0, 2]], rtol=0, atol=0)


def test_mjwarp_backend_refuses_noslip_visual_and_unknown_backends():
    with pytest.raises(UserError, match="env.physics.noslip_iterations"):
        make_base_env(compose_config("experiment=quickstart", "env.backend=mjwarp"), 2)
    with pytest.raises(UserError, match="obs=visual"):
        make_base_env(_config("obs=visual"), 2)
    # A config without the schema (a saved run's, say) is not checked when composed.
    cfg = OmegaConf.create(OmegaConf.to_container(compose_config("experiment=quickstart"), enum_to_str=True))
    cfg.env.backend = "bullet"
    with pytest.raises(UserError, match="env.backend=bullet"):
        make_base_env(cfg, 2)


def _leaves(node, prefix=""):
    if isinstance(node, dict):
        return {k: v for key, child in node.items() for k, v in _leaves(child, f"{prefix}{key}.").items()}
    return {prefix.rstrip("."): node}


def test_paper_gpu_departs_from_the_paper_only_where_its_comments_say():
    paper = _leaves(OmegaConf.to_container(compose_config("experiment=paper"), resolve=True, enum_to_str=True))
    gpu = _leaves(OmegaConf.to_container(compose_config("experiment=paper_gpu"), resolve=True, enum_to_str=True))
    changed = {key for key in paper.keys() | gpu.keys() if paper.get(key) != gpu.get(key)}
    departures = {"env.backend", "env.mjwarp.device", "env.physics.noslip_iterations", "device",
                  "collector.frames_per_batch", "collector.workers", "collector.worlds_per_worker",
                  "agent.ppo.minibatches"}
    assert changed - departures and all(key.startswith("obs.") for key in changed - departures), sorted(changed)
    assert (gpu["env.backend"], gpu["obs.name"], gpu["env.physics.noslip_iterations"]) == ("mjwarp", "state", 0)
    assert gpu["collector.total_frames"] == paper["collector.total_frames"] == 150_000_000
    # One episode of every world per batch; the paper's minibatch size, gradient steps per frame and rate.
    assert gpu["collector.frames_per_batch"] == gpu["collector.worlds_per_worker"] * gpu["env.episode_steps"]
    minibatch = lambda c: c["collector.frames_per_batch"] / c["agent.ppo.minibatches"]  # noqa: E731
    assert minibatch(gpu) == minibatch(paper)
    assert gpu["agent.ppo.epochs"] == paper["agent.ppo.epochs"] and gpu["agent.ppo.lr"] == paper["agent.ppo.lr"]
