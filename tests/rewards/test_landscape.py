"""The reward landscape under the CPU shaping: for every method, on every object of objects=quick, the oracle's
grasp earns more than hovering, hovering more than fleeing, and the grasp more than a knock-off, a scoop or a
prop."""

from __future__ import annotations

import numpy as np
import pytest
from hydra import compose, initialize_config_dir

from dexvip import paths
from dexvip.envs.factory import make_reward
from dexvip.evaluation.oracle_lift import register_configs as register_oracle_configs
from dexvip.rewards.landscape import BEHAVIOURS, KNOCK_OFF_DISTANCE, episode_return, trajectories, violations
from dexvip.sim.oracle import OracleParams
from dexvip.sim.world import load_assets, make_world
from tests.conftest import compose_config

pytestmark = pytest.mark.slow

# method option (or the ablation dexvip with reward=aff_touch) -> overrides
METHODS = {
    "dexvip": ["method=dexvip"], "graff": ["method=graff"], "aff_touch": ["method=dexvip", "reward=aff_touch"],
    "touch": ["method=touch"], "com": ["method=com"], "noprior": ["method=noprior"], "dapg": ["method=dapg"],
    "bc": ["method=bc"],
}
YAW = 0.3  # rad


@pytest.fixture(scope="module")
def runs():
    cfg = compose_config("experiment=quickstart")
    register_oracle_configs()
    with initialize_config_dir(config_dir=str(paths.conf_dir()), version_base="1.3"):
        params = OracleParams.from_config(compose("oracle").oracle)
    env = make_world(cfg.env, cfg.obs, load_assets(cfg.objects), seed=0)
    names = env.task.objects.names
    return {name: trajectories(env, params, index, YAW) for index, name in enumerate(names)}


def _returns(overrides, runs):
    cfg = compose_config("experiment=quickstart", *overrides)
    reward = make_reward(cfg, list(runs))
    return {name: {b: episode_return(reward, trajectory[b])[0] for b in BEHAVIOURS} for name, trajectory in runs.items()}


def test_the_trajectories_are_what_they_are_named(runs):
    for name, trajectory in runs.items():
        grasp, hover, flee = trajectory["grasp"], trajectory["hover"], trajectory["flee"]
        assert sum(q.lifted for q in grasp) >= 40 and grasp[-1].object_lift > 0.03, name
        assert sum(q.grasped for q in hover) <= 5 and not hover[-1].lifted, name
        hand_to_object = lambda q: np.linalg.norm(q.hand_points.mean(axis=0) - q.object_com)  # noqa: E731
        assert hand_to_object(hover[-1]) < 0.25 and hand_to_object(flee[-1]) > 0.35, name
        knocked = trajectory["knock_off"]
        assert any(q.hand_object_contact for q in knocked), name
        assert np.linalg.norm(knocked[-1].object_com[:2] - knocked[0].object_com[:2]) > KNOCK_OFF_DISTANCE - 0.2
        scoop = trajectory["scoop"]
        held_on_table = [q for q in scoop if q.grasped and q.hand_table_contact]
        assert len(held_on_table) >= 40 and all(q.object_lift == 0.0 for q in held_on_table), name
        propped_up = [q for q in trajectory["prop"] if q.grasped and q.hand_table_contact and q.object_lift > 0.02]
        assert len(propped_up) >= 30 and not any(q.lifted for q in propped_up), name


@pytest.mark.parametrize("method", list(METHODS))
def test_under_the_cpu_shaping_every_failure_earns_less_than_the_grasp(method, runs):
    for name, returns in _returns(METHODS[method], runs).items():
        assert violations(returns) == [], f"{method} on {name}: {returns}"


def test_the_check_fails_a_shaping_under_which_leaving_pays_as_much_as_hovering(runs):
    """Without R_reach, a success-only reward pays hovering and fleeing both 0 (and R_touch too)."""
    for method in ("noprior", "touch"):
        broken = {name: violations(r) for name, r in _returns([*METHODS[method], "reward.reach=0"], runs).items()}
        assert any("hover <= flee" in found for found in broken.values()), (method, broken)


def test_only_the_table_penalty_or_a_lift_paid_less_on_the_table_tells_a_prop_from_a_lift(runs):
    """R_lift paid in full while grasped (the CPU shaping's first 1.0M frames) pays a hand propped on the
    table as much as a lift: without R_table the prop ties the grasp, and R_lift paid at half with the hand on
    the table (reward.lift_on_table) restores the order."""
    tied = _returns(["method=dexvip", "reward.table=0", "reward.lift_on_table=1"], runs)
    assert all("grasp <= prop" in violations(r) for r in tied.values()), tied
    mended = _returns(["method=dexvip", "reward.table=0", "reward.lift_on_table=0.5"], runs)
    assert all(violations(r) == [] for r in mended.values()), mended
    for name, r in mended.items():
        assert r["grasp"] - r["prop"] > 10 * (tied[name]["grasp"] - tied[name]["prop"] + 1), name
