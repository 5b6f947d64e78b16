"""The scripted oracle: its planning rules, and that it lifts an easy object with actions in range."""

from __future__ import annotations

import numpy as np
import pytest
from hydra import compose, initialize_config_dir

from dexvip import paths
from dexvip.sim.oracle import OracleParams, OraclePolicy, OracleRunConfig, grasp_axis, heading_candidates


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


@pytest.fixture(scope="module")
def cup_world():
    from hydra.core.config_store import ConfigStore

    from dexvip.sim.objects import load_object
    from dexvip.sim.world import make_world

    ConfigStore.instance().store(name="oracle_schema", node=OracleRunConfig)
    with initialize_config_dir(config_dir=str(paths.conf_dir()), version_base="1.3"):
        cfg = compose("oracle")
    return make_world(cfg.env, cfg.obs, [load_object("cup")], seed=0)


def test_oracle_lifts_the_cup_with_actions_in_range(cup_world):
    env = cup_world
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
