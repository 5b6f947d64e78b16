"""The scripted oracle: its grasp-type rules, its heading search, and that it lifts an object with actions in range."""

from __future__ import annotations

import numpy as np
import pytest
from hydra import compose, initialize_config_dir

from dexvip import paths
from dexvip.evaluation.oracle_lift import OracleRunConfig
from dexvip.sim.oracle import (
    GraspType,
    OracleParams,
    OraclePolicy,
    choose_grasp_type,
    grasp_axis,
    heading_candidates,
    heading_distance,
    region_shape,
    run_episode,
)

rng = np.random.default_rng(0)


def box_surface(size, count=200) -> np.ndarray:
    """Points on the faces of a box of ``size`` (m) resting on z = 0, centred on x = y = 0."""
    points = (rng.random((count, 3)) - 0.5) * size + np.array([0.0, 0.0, size[2] / 2])
    face = rng.integers(0, 3, count)
    points[np.arange(count), face] = np.where(rng.random(count) < 0.5, 0.0, size[face]) - (
        np.array([size[0] / 2, size[1] / 2, 0.0])[face]
    )
    return points


def grasp_type_of(points: np.ndarray) -> GraspType:
    params = OracleParams()
    height = float(points[:, 2].max())
    return choose_grasp_type(region_shape(points, height, params.axis_aspect), params)


def test_grasp_types_follow_the_geometry():
    phone = box_surface(np.array([0.15, 0.06, 0.03]))
    assert grasp_type_of(phone) is GraspType.PINCH
    direction = rng.normal(size=(300, 3))
    sphere = 0.045 * direction / np.linalg.norm(direction, axis=1, keepdims=True) + np.array([0.0, 0.0, 0.045])
    assert grasp_type_of(sphere) is GraspType.CUP
    angle, z = rng.uniform(0, 2 * np.pi, 300), rng.uniform(0, 0.22, 300)
    bottle = np.column_stack([0.033 * np.cos(angle), 0.033 * np.sin(angle), z])
    # Round but taller than wide (a band, not a cap): the palm-down wrap (oracle docstring).
    assert grasp_type_of(bottle) is GraspType.WRAP
    handle = box_surface(np.array([0.2, 0.025, 0.025]))
    assert grasp_type_of(handle) is GraspType.WRAP
    # Rotating an object about z does not change its grasp.
    yaw = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    assert grasp_type_of(phone @ yaw.T) is GraspType.PINCH
    assert grasp_type_of(handle @ yaw.T) is GraspType.WRAP


def test_heading_goes_across_a_handle_and_towards_a_round_object():
    handle = np.column_stack([np.linspace(-0.1, 0.1, 20), np.zeros(20), np.full(20, 0.02)])
    handle[::2, 1] = 0.005
    axis = grasp_axis(handle, aspect=1.8)
    assert axis is not None and abs(axis[0]) == pytest.approx(1.0, abs=1e-3)
    # Across an x-axis handle is heading 0 or pi (fingers along +y or -y), never along the handle.
    first = heading_candidates(axis, toward=0.7, step=0.05)[0]
    assert min(abs(first), abs(abs(first) - np.pi)) < 0.05
    angles = np.linspace(0.0, 2 * np.pi, 20, endpoint=False)
    ring = np.column_stack([0.04 * np.cos(angles), 0.04 * np.sin(angles), np.full(20, 0.05)])
    assert grasp_axis(ring, aspect=1.8) is None
    assert heading_candidates(None, toward=0.7, step=0.05)[0] == pytest.approx(0.7, abs=0.03)


def oracle_world(name: str, *overrides: str):
    from hydra.core.config_store import ConfigStore

    from dexvip.sim.objects import load_object
    from dexvip.sim.world import make_world

    ConfigStore.instance().store(name="oracle_schema", node=OracleRunConfig)
    with initialize_config_dir(config_dir=str(paths.conf_dir()), version_base="1.3"):
        cfg = compose("oracle", overrides=list(overrides))
    return make_world(cfg.env, cfg.obs, [load_object(name)], seed=0)


@pytest.fixture(scope="module")
def ladle_world():
    return oracle_world("ladle")


def test_heading_search_reaches_a_handle_pointing_at_the_arm(ladle_world):
    env = ladle_world
    env.task.select_next_episode(0, 0.0)
    env.reset()
    params = OracleParams()
    oracle = OraclePolicy(env.task, params)
    oracle._setup(env.physics)
    # A handle along world y at a pan's handle height, pointing at the arm: across it is heading +-pi/2,
    # beyond the arm's reach.
    y = np.linspace(-0.12, 0.0, 20)
    handle = np.column_stack([np.where(np.arange(20) % 2, 0.01, -0.01), y, np.full(20, 0.05)])
    plan, targets = oracle.plan_region(env.physics, handle, top=0.06)
    assert plan.grasp_type is GraspType.WRAP
    assert plan.reachable
    assert float(heading_distance(np.array([plan.heading]), plan.axis, 0.0)[0]) <= params.heading_tolerance
    times, joints = targets
    assert np.all(np.diff(times) >= 0.0) and joints.shape == (len(times), 8)


def test_oracle_lifts_the_ladle_with_actions_in_range(ladle_world):
    env = ladle_world
    oracle = OraclePolicy(env.task, OracleParams())
    env.task.select_next_episode(0, 0.0)
    timestep = env.reset()
    actions = []
    while not timestep.last():
        action = oracle(env.physics)
        actions.append(action)
        timestep = env.step(action)
    actions = np.array(actions)
    assert actions.shape == (env.task.config.episode_steps, 30)
    assert np.all(np.abs(actions) <= 1.0)
    assert oracle.plan.reachable
    quantities = env.task.quantities
    assert quantities.lifted
    assert quantities.object_pos[2] > 0.05


@pytest.mark.parametrize(("name", "grasp_type"), [("door_knob", GraspType.CUP), ("stapler", GraspType.PINCH)])
def test_oracle_lifts_a_real_object_with_its_grasp_type(name, grasp_type):
    """The rules alone (no trials) give the real ContactDB door knob the cup and the stapler the pinch, and both
    lift at yaw 0 (results/oracle/README.md, rules alone: 10/10 and 5/10 of the yaws)."""
    env = oracle_world(name)
    oracle = OraclePolicy(env.task, OracleParams(trials=0))
    result = run_episode(env, oracle, 0, 0.0)
    assert oracle.plan.grasp_type is grasp_type
    assert result.lifted and result.final_height > 0.05


def test_oracle_lifts_under_relative_actions_along_its_planned_path():
    # The quickstart's world: each action moves the actuator targets at most 2% of their range.
    env = oracle_world("door_knob_standin", "env.action_mode=relative")
    oracle = OraclePolicy(env.task, OracleParams())
    env.task.select_next_episode(0, 0.5)
    timestep = env.reset()
    lifted_steps = 0
    while not timestep.last():
        timestep = env.step(oracle(env.physics))
        lifted_steps += env.task.quantities.lifted
    assert env.task.quantities.lifted and lifted_steps >= 50


@pytest.mark.parametrize(("name", "overrides"), [("cell_phone", ()), ("door_knob_standin", ("env.action_mode=relative",))])
def test_the_chosen_plans_trial_is_what_the_world_then_does_bit_for_bit(name, overrides):
    """The oracle chooses its plan by simulating candidates on a copy of the state (``OracleParams.trials``);
    the chosen one's trial must be the episode the world then runs: the same final joint positions, bit for bit,
    and the same outcome."""
    env = oracle_world(name, *overrides)
    oracle = OraclePolicy(env.task, OracleParams())
    result = run_episode(env, oracle, 0, 0.0)
    chosen = [trial for trial in oracle.trials if trial.plan is oracle.plan]
    assert len(chosen) == 1
    assert chosen[0].lifted == result.lifted
    np.testing.assert_array_equal(chosen[0].qpos, env.physics.data.qpos)


def test_trials_lift_an_object_the_rules_plan_drops():
    """The real cell phone at yaw 0: the rules' plan (the pinch) does not end lifted; a later candidate does,
    and the oracle executes it."""
    env = oracle_world("cell_phone")
    untried = run_episode(env, OraclePolicy(env.task, OracleParams(trials=0)), 0, 0.0)
    assert untried.plan.grasp_type is GraspType.PINCH and not untried.lifted
    oracle = OraclePolicy(env.task, OracleParams(trials=12))
    tried = run_episode(env, oracle, 0, 0.0)
    assert tried.lifted and tried.final_height > 0.05
    assert not oracle.trials[0].lifted and oracle.trials[-1].lifted and 1 < len(oracle.trials) <= 12
    assert oracle.plan is oracle.trials[-1].plan and oracle.trials[0].plan.grasp_type is GraspType.PINCH
