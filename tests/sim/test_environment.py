"""The composer environment's own step and observation updater give what composer's would."""

from __future__ import annotations

import types

import mujoco
import numpy as np
import pytest
from dm_control import composer
from dm_control.composer.observation import updater as composer_updater

from dexvip.sim.environment import WorldStepper
from dexvip.sim.world import load_assets, make_world
from tests.conftest import compose_config


@pytest.fixture(scope="module")
def cfg():
    return compose_config("objects=smoke")


def _composer_stepped(world):
    """``world`` stepped by composer's ``Environment.step`` (a physics call per substep) with composer's
    ``Updater``, as a plain ``composer.Environment`` would."""
    world.step = types.MethodType(composer.Environment.step, world)
    world._observation_updater = composer_updater.Updater(  # noqa: SLF001
        world.task.observables, world.task.physics_steps_per_control_step, True
    )
    return world


def _rollout(world, actions, index=0, yaw=0.7):
    world.task.select_next_episode(index, yaw)
    observations = [world.reset().observation]
    for action in actions:
        observations.append(world.step(action).observation)
    return observations, world.physics.data.qpos.copy()


def test_one_call_step_and_direct_observations_match_composers(cfg):
    assets = load_assets(cfg.objects)
    fast = make_world(cfg.env, cfg.obs, assets, seed=0)
    reference = _composer_stepped(make_world(cfg.env, cfg.obs, assets, seed=0))
    actions = np.random.default_rng(3).uniform(-1, 1, size=(60, 30))
    fast_obs, fast_qpos = _rollout(fast, actions)
    ref_obs, ref_qpos = _rollout(reference, actions)
    assert fast._observation_updater.direct  # noqa: SLF001
    np.testing.assert_array_equal(fast_qpos, ref_qpos)
    assert len(fast_obs) == len(ref_obs) == 61
    for t, (mine, theirs) in enumerate(zip(fast_obs, ref_obs)):
        assert mine.keys() == theirs.keys()
        for key in theirs:
            assert mine[key].dtype == theirs[key].dtype, key
            np.testing.assert_array_equal(mine[key], theirs[key], err_msg=f"{key} at step {t}")
    # The hand moved and touched things: the comparison is not of idle states.
    assert np.abs(np.diff([o["joint_pos"] for o in ref_obs], axis=0)).max() > 1e-3


def test_an_observable_off_the_default_schedule_gets_composers_own_step(cfg):
    world = make_world(cfg.env, cfg.obs, load_assets(cfg.objects), seed=0)
    substeps = world.task.physics_steps_per_control_step
    world.task.observables["joint_pos"].delay = substeps  # delivered one control step late
    world.reset()
    assert not world._observation_updater.direct  # noqa: SLF001
    previous = world.task.quantities.joint_pos
    rng = np.random.default_rng(0)
    for _ in range(5):
        timestep = world.step(rng.uniform(-1, 1, 30))
        np.testing.assert_array_equal(timestep.observation["joint_pos"], previous)
        previous = world.task.quantities.joint_pos
    assert not np.array_equal(timestep.observation["joint_pos"], world.task.quantities.joint_pos)


def test_a_physics_warning_ends_the_episode_as_divergent(cfg):
    world = make_world(cfg.env, cfg.obs, load_assets(cfg.objects), seed=0)
    world.reset()
    world.physics.data.qvel[:] = 1e12  # MuJoCo flags the state (mjWARN_BADQACC or BADQVEL) and resets it
    timestep = world.step(np.zeros(30))
    assert timestep.last() and timestep.discount == 0.0


@pytest.mark.parametrize("mode", ["absolute", "relative"])
def test_ctrl_targets_replay_an_episode_on_bare_mujoco(mode):
    cfg = compose_config("objects=smoke", f"env.action_mode={mode}")
    world = make_world(cfg.env, cfg.obs, load_assets(cfg.objects), seed=0)
    model, data = world.physics.model.ptr, world.physics.data.ptr
    actions = np.random.default_rng(1).uniform(-1, 1, size=(40, 30))
    world.task.select_next_episode(0, 0.4)
    world.reset()
    for action in actions:
        world.step(action)
    stepped_by_env = data.qpos.copy()
    world.task.select_next_episode(0, 0.4)
    world.reset()
    for ctrl in world.task.ctrl_targets(actions):
        data.ctrl[:] = ctrl
        mujoco.mj_step(model, data, 5)
    np.testing.assert_array_equal(data.qpos, stepped_by_env)


def test_worlds_stepped_on_physics_threads_match_worlds_stepped_one_by_one(cfg):
    """``WorldStepper(threads=2)`` runs the worlds' physics on two threads: every world's observations and
    final state equal those of stepping it alone with ``step``, and a world that must take composer's own
    step (a delayed observable) is stepped that way within the same batch."""
    assets = load_assets(cfg.objects)
    actions = np.random.default_rng(5).uniform(-1, 1, size=(40, 3, 30))

    def worlds():
        made = [make_world(cfg.env, cfg.obs, assets, seed=10 + i) for i in range(3)]
        made[2].task.observables["joint_pos"].delay = 1  # composer's own step for this one
        for i, world in enumerate(made):
            world.task.select_next_episode(i % len(assets), 0.3 * i)
            world.reset()
        return made

    alone = worlds()
    expected = [[world.step(a[i]).observation for a in actions] for i, world in enumerate(alone)]
    batched = worlds()
    stepper = WorldStepper(threads=2)
    got = [[], [], []]
    for a in actions:
        for i, timestep in enumerate(stepper.step(batched, a)):
            got[i].append(timestep.observation)
    stepper.close()
    assert not batched[2]._observation_updater.direct and batched[0]._observation_updater.direct  # noqa: SLF001
    for i in range(3):
        np.testing.assert_array_equal(batched[i].physics.data.qpos, alone[i].physics.data.qpos)
        for t, (mine, theirs) in enumerate(zip(got[i], expected[i])):
            for key in theirs:
                np.testing.assert_array_equal(mine[key], theirs[key], err_msg=f"world {i} {key} at step {t}")
    assert not np.array_equal(batched[0].physics.data.qpos, batched[1].physics.data.qpos)
