"""Each reward term on constructed per-step quantities."""

from __future__ import annotations

import numpy as np
import pytest

from dexvip.rewards import (
    AffordanceReward,
    ComReward,
    LiftReward,
    PoseReward,
    ReachReward,
    RewardFunction,
    SuccessReward,
    TouchReward,
    chamfer_distance,
    make_reward_function,
)
from dexvip.rewards.terms import JOINT_LEVELS, TablePenalty
from dexvip.sim import adroit_model
from dexvip.sim.batch import BatchQuantities
from dexvip.sim.task import StepQuantities
from tests.conftest import compose_config

RNG = np.random.default_rng(0)
TARGET = RNG.uniform(-0.5, 0.5, 30)
WEIGHTS = {"wrist": 1.0, "knuckle": 0.75, "middle": 0.5, "distal": 0.25}


def quantities(**changes) -> StepQuantities:
    base = dict(
        object_name="mug", grasped=False, lifted=False, hand_object_contact=False, object_table_contact=True,
        hand_table_contact=False, touch=np.zeros(21, bool), touch_fraction=0.0,
        hand_points=RNG.uniform(-0.1, 0.1, (10, 3)), aff_points=RNG.uniform(-0.1, 0.1, (20, 3)),
        object_pos=np.zeros(3), object_quat=np.array([1.0, 0, 0, 0]),
        object_com=np.zeros(3), object_lift=0.0, joint_pos=TARGET.copy(), joint_vel=np.zeros(30),
    )
    base.update(changes)
    # As the world computes them: the pairwise hand–affordance distances of these points.
    base.setdefault("hand_aff_dist", np.linalg.norm(base["hand_points"][:, None] - base["aff_points"], axis=-1))
    base.setdefault("true_hand_aff_dist", base["hand_aff_dist"])
    return StepQuantities(**base)


def touching(fraction: float) -> dict:
    active = int(round(fraction * 21))
    touch = np.zeros(21, bool)
    touch[:active] = True
    return {"touch": touch, "touch_fraction": active / 21}


def test_chamfer_is_zero_for_identical_sets_and_grows_with_offset():
    points = RNG.uniform(-0.1, 0.1, (20, 3))
    assert chamfer_distance(points, points) == 0.0
    distances = [chamfer_distance(points[:10], points + [0, 0, d]) for d in (0.01, 0.05, 0.2)]
    assert 0 < distances[0] < distances[1] < distances[2]
    # Squared distances, summed both ways: a single pair at offset d gives 2 d^2.
    assert chamfer_distance(np.zeros((1, 3)), np.array([[0.0, 0.0, 0.1]])) == pytest.approx(0.02)


def test_lift_reward_pays_the_height_gained_while_grasped_only():
    lift = LiftReward(height=0.1)
    held = dict(grasped=True, lifted=True, hand_object_contact=True, object_table_contact=False)
    assert lift(quantities(**held, object_lift=0.05)) == pytest.approx(0.5)
    assert lift(quantities(**held, object_lift=0.3)) == 1.0
    assert lift(quantities(**held, object_lift=-0.01)) == 0.0
    # Scooped onto fingers that lie on the table: paid for its (small) height too.
    assert lift(quantities(**dict(held, lifted=False, hand_table_contact=True), object_lift=0.01)) == pytest.approx(0.1)
    # Knocked up in the air or still on the table: nothing.
    assert lift(quantities(object_lift=0.05)) == 0.0
    assert lift(quantities(hand_object_contact=True, object_lift=0.05)) == 0.0


@pytest.mark.parametrize("on_table", [0.0, 0.5, 1.0])
def test_lift_reward_pays_a_hand_propped_on_the_table_its_fraction_of_a_lift(on_table):
    lift = LiftReward(height=0.1, on_table=on_table)
    held = dict(grasped=True, hand_object_contact=True, object_table_contact=False, object_lift=0.07)
    assert lift(quantities(**held, lifted=True)) == pytest.approx(0.7)
    assert lift(quantities(**held, lifted=False, hand_table_contact=True)) == pytest.approx(0.7 * on_table)
    assert lift(quantities(object_lift=0.07, lifted=False)) == 0.0


def test_a_reward_functions_term_takes_new_parameters_and_the_others_keep_theirs():
    function = RewardFunction([(20.0, LiftReward(height=0.1)), (1.0, TablePenalty())])
    propped = quantities(grasped=True, hand_object_contact=True, object_table_contact=False, lifted=False,
                         hand_table_contact=True, object_lift=0.07)
    assert function(propped)[0] == pytest.approx(20 * 0.7 - 1)
    function.set_term("lift", on_table=0.0)
    assert function.term("lift") == LiftReward(height=0.1, on_table=0.0)
    assert function(propped) == (pytest.approx(-1.0), {"lift": 0.0, "table": -1.0})


def test_table_penalty_is_minus_one_while_the_hand_touches_the_table():
    assert TablePenalty()(quantities(hand_table_contact=True)) == -1.0
    assert TablePenalty()(quantities(hand_table_contact=False)) == 0.0


def test_table_penalty_while_grasped_charges_the_scoop_only():
    scoop = TablePenalty(while_grasped=True)
    held = dict(grasped=True, hand_object_contact=True, object_table_contact=False)
    # The object held on fingers that lie on the table: charged.
    assert scoop(quantities(**held, hand_table_contact=True)) == -1.0
    # Held in the air: free.
    assert scoop(quantities(**held, hand_table_contact=False)) == 0.0
    # Reaching over or pressing on the table without holding the object: free.
    assert scoop(quantities(hand_table_contact=True)) == 0.0
    assert scoop(quantities(hand_table_contact=True, hand_object_contact=True, object_table_contact=True)) == 0.0


def test_affordance_reward_is_minus_chamfer_and_zero_below_the_threshold():
    q = quantities()
    value = chamfer_distance(q.hand_points, q.aff_points)
    assert AffordanceReward(threshold=0.0)(q) == pytest.approx(-value)
    assert AffordanceReward(threshold=value * 1.01)(q) == 0.0


def test_pose_reward_zero_at_target_negative_away_weighted_and_gated_by_touch():
    reward = PoseReward(lambda name: TARGET, WEIGHTS, fraction=0.3)
    assert reward(quantities(**touching(0.5))) == 0.0
    index = {name: i for i, name in enumerate(adroit_model.JOINTS)}
    n_weights = sum(WEIGHTS[level] * len(joints) for level, joints in JOINT_LEVELS.items())
    errors = {}
    for level, joints in JOINT_LEVELS.items():
        pose = TARGET.copy()
        pose[index[joints[0]]] += 0.2
        errors[level] = reward(quantities(joint_pos=pose, **touching(0.5)))
        assert errors[level] == pytest.approx(-0.2 * WEIGHTS[level] / n_weights)
    assert errors["wrist"] < errors["knuckle"] < errors["middle"] < errors["distal"] < 0
    # The arm's joints do not count.
    pose = TARGET.copy()
    pose[index["ARRx"]] += 0.5
    assert reward(quantities(joint_pos=pose, **touching(0.5))) == 0.0
    # Gated off below 30% touch, on at 30%.
    away = TARGET + 0.3
    assert reward(quantities(joint_pos=away, **touching(0.2))) == 0.0
    assert reward(quantities(joint_pos=away, **touching(0.35))) < 0


def test_touch_reward_toggles_at_thirty_percent():
    reward = TouchReward(fraction=0.3)
    assert reward(quantities(touch_fraction=6 / 21)) == 0.0  # 28.6%
    assert reward(quantities(touch_fraction=7 / 21)) == 1.0  # 33.3%


def test_success_reward_follows_the_grasp_flag():
    assert SuccessReward()(quantities(grasped=True)) == 1.0
    assert SuccessReward()(quantities(grasped=False)) == 0.0


def test_com_reward_rises_as_the_hand_nears_the_object():
    com = np.array([0.0, 0.0, 0.05])
    values = [ComReward()(quantities(object_com=com, hand_points=com + [0, 0, d] + RNG.normal(0, 1e-3, (10, 3)))) for d in (0.3, 0.1, 0.01)]
    assert values[0] < values[1] < values[2] <= 0


def test_affordance_reward_while_grasped_is_scaled_and_the_approach_is_not():
    far = dict(hand_points=np.full((10, 3), 0.2), aff_points=np.zeros((20, 3)))
    plain = AffordanceReward(threshold=0.0)
    scaled = AffordanceReward(threshold=0.0, grasped_scale=20.0)
    assert scaled(quantities(**far)) == plain(quantities(**far)) < 0
    assert scaled(quantities(grasped=True, **far)) == pytest.approx(20 * plain(quantities(grasped=True, **far)))


def test_affordance_grasp_bonus_pays_a_grasp_more_the_nearer_it_sits_to_the_region():
    """The bonus is paid in full while grasped with the mean hand point within the radius, e^-1 of it one
    falloff beyond, and not at all without a grasp; R_aff's penalty is as without it."""
    plain = AffordanceReward(threshold=0.0)
    bonus = AffordanceReward(threshold=0.0, grasp_bonus=20.0, grasp_radius=0.03, grasp_falloff=0.02)
    aff = np.zeros((20, 3))
    at = lambda d, grasped: quantities(grasped=grasped, aff_points=aff, hand_points=np.tile([d, 0.0, 0.0], (10, 1)))  # noqa: E731
    for d in (0.01, 0.03, 0.05, 0.09):
        assert bonus(at(d, False)) == pytest.approx(plain(at(d, False)))
    extra = {d: bonus(at(d, True)) - plain(at(d, True)) for d in (0.01, 0.03, 0.05, 0.09)}
    assert extra[0.01] == pytest.approx(20.0) and extra[0.03] == pytest.approx(20.0)
    assert extra[0.05] == pytest.approx(20.0 * np.exp(-1.0)) and extra[0.09] == pytest.approx(20.0 * np.exp(-3.0))


def test_affordance_grasp_bonus_pays_its_on_table_fraction_while_the_hand_touches_the_table():
    bonus = AffordanceReward(threshold=0.0, grasp_bonus=20.0, grasp_bonus_on_table=0.25)
    plain = AffordanceReward(threshold=0.0)
    near = dict(aff_points=np.zeros((20, 3)), hand_points=np.full((10, 3), 0.01), grasped=True)
    lifted, propped = quantities(lifted=True, **near), quantities(lifted=False, hand_table_contact=True, **near)
    assert bonus(lifted) - plain(lifted) == pytest.approx(20.0)
    assert bonus(propped) - plain(propped) == pytest.approx(5.0)


def test_reach_reward_is_flat_within_its_radius_and_minus_the_excess_beyond():
    com = np.array([0.0, 0.0, 0.05])
    at = lambda d: quantities(object_com=com, hand_points=np.tile(com + [0.0, d, 0.0], (10, 1)))  # noqa: E731
    reach = ReachReward(radius=0.1)
    assert reach(at(0.0)) == 0.0 and reach(at(0.09)) == 0.0
    assert reach(at(0.3)) == pytest.approx(-0.2) and reach(at(0.8)) == pytest.approx(-0.7)


def test_reward_function_weights_and_reports_terms():
    function = RewardFunction([(2.0, SuccessReward()), (0.5, TouchReward(0.3)), (0.0, ComReward())])
    total, terms = function(quantities(grasped=True, touch_fraction=0.5))
    assert terms == {"succ": 1.0, "touch": 1.0}
    assert total == pytest.approx(2.5)


def test_a_batch_gives_every_world_the_values_it_gets_alone():
    """Both backends call the terms on all their worlds at once: in a batch that covers each term's cases
    (grasped or not, touch below and above the gates, lift heights, table contact, hands near and far, two
    objects' target poses), every world gets the value it gets in a batch of its own."""
    terms = [
        (1.0, SuccessReward()), (0.5, AffordanceReward(threshold=0.002, distance_cap=0.3, grasped_scale=3.0)),
        (0.5, AffordanceReward(threshold=0.0, grasp_bonus=2.0, grasp_falloff=0.05, grasp_bonus_on_table=0.5,
                               name="aff_bonus")),
        (0.3, TouchReward(0.3)), (0.2, ComReward()), (0.4, LiftReward(0.1)),
        (0.4, LiftReward(0.1, on_table=0.5, name="lift_on_table")), (0.1, TablePenalty()),
        (0.1, TablePenalty(while_grasped=True, name="scoop")), (0.6, ReachReward(0.1)),
        (0.7, PoseReward(lambda name: TARGET if name == "mug" else -TARGET, WEIGHTS, 0.3)),
    ]
    function = RewardFunction(terms)
    steps = []
    for i in range(24):
        grasped = bool(i % 2)
        scale = (0.02, 0.1, 0.6)[i % 3]
        steps.append(quantities(
            object_name=("mug", "apple")[i % 4 // 2], grasped=grasped, lifted=grasped and i % 3 == 0,
            hand_object_contact=grasped, object_table_contact=not grasped, hand_table_contact=i % 5 < 2,
            hand_points=RNG.uniform(-scale, scale, (10, 3)), aff_points=RNG.uniform(-0.05, 0.05, (20, 3)),
            object_com=RNG.uniform(-0.05, 0.05, 3), object_lift=(i % 7 - 2) * 0.03,
            joint_pos=TARGET + RNG.normal(0, 0.2, 30), **touching((i % 6) / 10),
        ))
    total, values = function.batched(BatchQuantities.from_steps(steps, ("apple", "mug")))
    for i, q in enumerate(steps):
        expected_total, expected = function(q)
        assert {name: float(v[i]) for name, v in values.items()} == pytest.approx(expected, rel=1e-12, abs=1e-15)
        assert float(total[i]) == pytest.approx(expected_total, rel=1e-12, abs=1e-15)
    # The batch covers both sides of every gate.
    for name in ("succ", "touch", "lift", "lift_on_table", "table", "scoop", "reach", "pose", "aff_bonus"):
        assert len(set(values[name].tolist())) > 1, name


@pytest.mark.parametrize("name", ["full", "aff", "aff_touch", "touch", "com", "succ"])
def test_every_reward_option_builds_its_terms(name):
    cfg = compose_config(f"reward={name}")
    function = make_reward_function(cfg.reward, lambda object_name: TARGET)
    expected = {k for k in ("succ", "aff", "touch", "com", "pose", "lift", "table", "reach") if getattr(cfg.reward, k)}
    assert set(function.term_names) == expected


def test_pose_reward_without_priors_is_a_clear_error():
    cfg = compose_config("reward=full")
    with pytest.raises(ValueError, match="priors"):
        make_reward_function(cfg.reward, None)


def test_unknown_pose_level_names_the_field():
    with pytest.raises(ValueError, match="reward.pose_weights"):
        PoseReward(lambda n: TARGET, {"thumbs": 1.0}, 0.3)


@pytest.mark.slow
def test_a_priors_file_without_the_trained_object_is_an_error_at_start(tmp_path):
    import subprocess
    import sys

    from dexvip.envs.factory import make_reward

    cfg = compose_config("reward=full")
    make_reward(cfg, ["mug", "apple"])
    with pytest.raises(ValueError, match="not_an_object"):
        make_reward(cfg, ["mug", "not_an_object"])
    # The same through the command line: one line naming the object and the file, before training.
    result = subprocess.run(
        [sys.executable, "-m", "dexvip.train", "experiment=smoke", "reward=full", "objects=custom",
         f"objects.mesh_files=[{_box_mesh(tmp_path)}]", f"hydra.run.dir={tmp_path / 'run'}"],
        capture_output=True, text=True, timeout=180,
    )
    assert result.returncode != 0 and "Traceback" not in result.stderr
    assert "box_mesh" in result.stderr
    assert not (tmp_path / "run" / "metrics.jsonl").exists()


def _box_mesh(folder):
    import trimesh

    path = folder / "box_mesh.stl"
    trimesh.creation.box((0.05, 0.05, 0.05)).export(path)
    return path
