"""The composer world: every object runs, contacts and flags are right, yaws and affordance points behave."""

from __future__ import annotations

import dataclasses
import subprocess
import sys
import time

import numpy as np
import pytest
import trimesh

from dexvip import paths
from dexvip.sim import adroit_model
from dexvip.sim.objects import load_object, object_set
from dexvip.sim.task import SimulationError
from dexvip.sim.world import load_assets, make_world
from tests.conftest import compose_config, requires_render


@pytest.fixture(scope="module")
def cfg():
    return compose_config("objects=all")


@pytest.fixture(scope="module")
def world_all(cfg):
    return make_world(cfg.env, cfg.obs, load_assets(cfg.objects), seed=0)


def _box_asset(name="box", size=(0.06, 0.06, 0.12), drop=0.0):
    box = trimesh.creation.box(size)
    box.apply_translation((0, 0, size[2] / 2 - drop))
    return dataclasses.replace(
        load_object("apple"), name=name, pieces=(np.asarray(box.vertices),), affordance_points=np.asarray(box.vertices[:8]).repeat(3, 0)[:20]
    )


@pytest.mark.slow
def test_all_27_objects_build_reset_and_run_without_warnings(world_all):
    env = world_all
    assert env.task.objects.names == object_set("all") and len(object_set("all")) == 27
    rng = np.random.default_rng(0)
    physics = env.physics
    compiled = physics.model.ptr
    for index, name in enumerate(env.task.objects.names):
        env.task.select_next_episode(index, None)
        timestep = env.reset()
        steps = 0
        while not timestep.last():
            timestep = env.step(rng.uniform(-1, 1, 30))
            steps += 1
        assert steps == 200, name
        assert np.isfinite(physics.data.qpos).all(), name
        assert physics.data.warning.number.sum() == 0, f"{name}: MuJoCo warnings {physics.data.warning.number}"
        assert env.task.quantities.object_name == name
    # Switching objects never recompiled the model.
    assert env.physics.model.ptr is compiled


def test_object_switching_reset_is_fast(world_all):
    env = world_all
    start = time.perf_counter()
    for index in range(10):
        env.task.select_next_episode(index, 0.0)
        env.reset()
    assert (time.perf_counter() - start) / 10 < 0.02  # a recompile costs 60-80 ms


def test_yaws_cover_0_to_180_degrees(cfg):
    env = make_world(cfg.env, cfg.obs, load_assets(compose_config("objects=smoke").objects), seed=1)
    yaws = []
    for _ in range(200):
        env.reset()
        yaws.append(np.rad2deg(env.task.episode_yaw))
        w, x, y, z = env.task.quantities.object_quat
        assert np.isclose(np.rad2deg(2 * np.arctan2(z, w)) % 360, yaws[-1] % 360, atol=1e-3)
    yaws = np.array(yaws)
    assert yaws.min() >= 0 and yaws.max() <= 180
    assert yaws.min() < 10 and yaws.max() > 170
    assert np.histogram(yaws, bins=4, range=(0, 180))[0].min() > 25


def test_affordance_points_move_with_the_object(cfg):
    env = make_world(cfg.env, cfg.obs, [load_object("mug")], seed=0)
    env.reset()
    task, physics = env.task, env.physics
    local = task.objects.affordance_points_local()
    yaw = 0.7
    quat = np.array([np.cos(yaw / 2), 0, 0, np.sin(yaw / 2)])
    position = np.array([0.05, -0.03, 0.3])
    task.objects.set_pose(physics, position, quat)
    physics.forward()
    task.after_step(physics, None)
    rotation = np.array([[np.cos(yaw), -np.sin(yaw), 0], [np.sin(yaw), np.cos(yaw), 0], [0, 0, 1]])
    np.testing.assert_allclose(task.quantities.aff_points, position + local @ rotation.T, atol=1e-9)
    hand = task.quantities.hand_points
    expected = np.linalg.norm(hand[:, None] - task.quantities.aff_points[None], axis=-1)
    np.testing.assert_allclose(task.quantities.hand_aff_dist, expected)


def _place_at_site(env, site_name, depth):
    """Put the object (a box) so that its top face is ``depth`` (m) above the bottom of a hand site."""
    physics = env.physics
    site = physics.named.data.site_xpos[f"adroit/{site_name}"]
    env.task.objects.set_pose(physics, np.array([site[0], site[1], site[2] - 0.12 + depth]), np.array([1.0, 0, 0, 0]))
    physics.forward()
    env.task.after_step(physics, None)
    return env.task.quantities


def test_touch_fires_when_a_fingertip_presses_the_object(cfg):
    # A narrow column under the index fingertip only.
    env = make_world(cfg.env, cfg.obs, [_box_asset(size=(0.015, 0.015, 0.12))], seed=0)
    env.reset()
    assert not env.task.quantities.touch.any()
    q = _place_at_site(env, "Tch_fftip", depth=-0.002)
    index = adroit_model.TOUCH_SITES.index("Tch_fftip")
    assert q.touch[index]
    assert q.touch_fraction == pytest.approx(q.touch.sum() / 21)
    assert q.touch.sum() == 1, "only the pressed fingertip's sensor fires"


def test_grasp_and_lift_flags_on_constructed_states(cfg):
    env = make_world(cfg.env, cfg.obs, [_box_asset(size=(0.015, 0.015, 0.12))], seed=0)
    env.task.select_next_episode(0, 0.0)
    env.reset()
    physics, task = env.physics, env.task
    physics.step(50)  # the object settles the 0.5 mm it was dropped from
    task.after_step(physics, None)
    resting = task.quantities
    assert resting.object_table_contact and not resting.hand_object_contact
    assert not resting.grasped and not resting.lifted
    # Held in the air: the box pressed against a fingertip, far above the table.
    held = _place_at_site(env, "Tch_mftip", depth=-0.002)
    assert held.hand_object_contact and not held.object_table_contact and not held.hand_table_contact
    assert held.grasped and held.lifted
    # The same grasp with the hand touching the table: grasped, not lifted. The whole table is raised until
    # the forearm rests on it, while the short box under the fingertip stays clear of it.
    short = make_world(cfg.env, cfg.obs, [_box_asset(size=(0.015, 0.015, 0.03))], seed=0)
    short.task.select_next_episode(0, 0.0)
    short.reset()
    forearm = short.physics.named.data.geom_xpos["adroit/C_forearm1"]
    radius = short.physics.named.model.geom_size["adroit/C_forearm1"][0]
    short.physics.named.model.body_pos["table"] = (0.0, 0.0, forearm[2] - radius + 0.002)
    site = short.physics.named.data.site_xpos["adroit/Tch_mftip"]
    short.task.objects.set_pose(short.physics, np.array([site[0], site[1], site[2] - 0.03 - 0.002]), np.array([1.0, 0, 0, 0]))
    short.physics.forward()
    short.task.after_step(short.physics, None)
    on_table = short.task.quantities
    assert on_table.hand_table_contact and not on_table.object_table_contact
    assert on_table.grasped and not on_table.lifted


def test_an_object_starting_inside_the_table_is_an_error_naming_it(cfg):
    env = make_world(cfg.env, cfg.obs, [_box_asset(name="sunken_box", drop=0.01)], seed=0)
    with pytest.raises(SimulationError, match="sunken_box"):
        env.reset()


def test_an_object_too_large_for_the_table_is_an_error_naming_it(cfg):
    """A 70 cm wide object (a mesh in the wrong units, say) would cross the rim at some yaw; 60 cm fits."""
    with pytest.raises(SimulationError, match=r"'wide_box'.*49\.5 cm from its centre.*44\.0 cm.*units or scale"):
        make_world(cfg.env, cfg.obs, [_box_asset(name="wide_box", size=(0.7, 0.7, 0.05))], seed=0)
    make_world(cfg.env, cfg.obs, [_box_asset(name="wide_box", size=(0.6, 0.6, 0.05))], seed=0)


@pytest.mark.slow
def test_objects_off_the_table_in_their_files_are_placed_or_refused_in_one_line(tmp_path, shared_data):
    """The real light bulb lies centred on the origin in its folder: loaded as is it rests on the table; with
    objects.keep_frame=true the command stops with one line naming the file, before any episode."""
    folder = shared_data / "contactdb" / "light_bulb"
    command = [sys.executable, "-m", "dexvip.evaluation.oracle_lift", "objects=custom", f"objects.contactdb_dirs=[{folder}]",
               "yaws=1", "env.episode_steps=20"]
    placed = subprocess.run(command, capture_output=True, text=True, timeout=300, cwd=paths.repo_root())
    assert placed.returncode == 0, placed.stderr[-2000:]
    assert placed.stdout.splitlines()[-1].endswith("(0/1 objects lifted at least once)")
    kept = subprocess.run([*command, "objects.keep_frame=true"], capture_output=True, text=True, timeout=300,
                          cwd=paths.repo_root())
    assert kept.returncode != 0 and "Traceback" not in kept.stderr
    last = kept.stderr.strip().splitlines()[-1]
    assert last.startswith("error: object 'light_bulb'") and f"{folder}/object.json" in last
    assert "47.4 mm below the table" in last


def test_an_object_falling_through_the_table_is_an_error_naming_it(cfg):
    env = make_world(cfg.env, cfg.obs, [_box_asset(name="ghost_box")], seed=0)
    env.reset()
    table = env.physics.named.model.geom_contype["table_top"]
    env.physics.named.model.geom_conaffinity["table_top"] = 0
    env.physics.named.model.geom_contype["table_top"] = 0
    with pytest.raises(SimulationError, match="ghost_box.*fell through"):
        for _ in range(100):
            env.step(np.zeros(30))
    env.physics.named.model.geom_contype["table_top"] = table


@requires_render
def test_visual_observables_have_documented_shapes_and_see_the_object():
    cfg = compose_config("objects=smoke", "obs=visual")
    env = make_world(cfg.env, cfg.obs, load_assets(cfg.objects), seed=0)
    observation = env.reset().observation
    size = cfg.obs.image_size
    assert observation["rgb"].shape == (3, size, size) and observation["rgb"].dtype == np.uint8
    assert observation["depth"].shape == (1, size, size) and observation["depth"].dtype == np.float32
    assert observation["aff_map"].shape == (1, size, size)
    assert set(np.unique(observation["aff_map"])) <= {0.0, 1.0}
    assert observation["aff_map"].sum() > 0, "the object at the table centre is in the hand camera's view"
    # Depth is metric: the table lies between 0.2 and 2 m from the camera.
    assert 0.2 < np.median(observation["depth"]) < 2.0
    assert observation["rgb"].std() > 5


def test_relative_actions_move_the_targets_by_steps_from_the_initial_pose():
    cfg = compose_config("objects=quick", "env.action_mode=relative", "env.relative_action_step=0.05")
    env = make_world(cfg.env, cfg.obs, load_assets(cfg.objects), seed=0)
    env.reset()
    task = env.task
    low, high = env.physics.model.actuator_ctrlrange.T
    start = task.ctrl_target.copy()
    # A zero action holds the targets: the hand stays where the episode put it.
    env.step(np.zeros(30))
    np.testing.assert_allclose(task.ctrl_target, start)
    action = np.zeros(30)
    action[2], action[9] = 1.0, -0.5  # raise the arm (ARTz), open a finger joint
    env.step(action)
    expected = np.clip(start + action * 0.05 * (high - low), low, high)
    np.testing.assert_allclose(task.ctrl_target, expected)
    np.testing.assert_allclose(env.physics.data.ctrl, expected)
    np.testing.assert_allclose(env.step(np.zeros(30)).observation["ctrl_target"], expected)
    # Targets stay inside the actuators' ranges however long an action is held.
    for _ in range(40):
        env.step(np.ones(30))
    np.testing.assert_allclose(task.ctrl_target, high)
    # action_from_ctrl gives the step towards a target pose, saturated at one step's reach.
    np.testing.assert_allclose(task.action_from_ctrl(high), np.zeros(30), atol=1e-12)
    assert (task.action_from_ctrl(low) == -1.0).all()


def test_the_step_towards_a_pose_keeps_its_direction_under_relative_actions():
    cfg = compose_config("objects=quick", "env.action_mode=relative")
    env = make_world(cfg.env, cfg.obs, load_assets(cfg.objects), seed=0)
    env.reset()
    task = env.task
    low, high = env.physics.model.actuator_ctrlrange.T
    far = low + np.linspace(0.1, 0.9, 30) * (high - low)
    steps = (far - task.ctrl_target) / (cfg.env.relative_action_step * (high - low))
    assert np.abs(steps).max() > 1.0
    # The longest step along the line to the pose: the farthest actuator a full step, the others in proportion
    # (clipped actuator by actuator, the nearer ones would arrive first and the path would bend).
    np.testing.assert_allclose(task.action_towards_ctrl(far), steps / np.abs(steps).max(), rtol=1e-12)
    gap = far - task.ctrl_target
    near = task.ctrl_target + 0.5 * cfg.env.relative_action_step * (high - low) * np.sign(gap)
    np.testing.assert_allclose(task.action_towards_ctrl(near), 0.5 * np.sign(gap), rtol=1e-9)
    env.step(task.action_towards_ctrl(near))
    np.testing.assert_allclose(task.ctrl_target, near, rtol=1e-12)


def test_the_step_towards_a_pose_is_the_absolute_action_under_absolute_actions():
    cfg = compose_config("objects=quick", "env.action_mode=absolute")
    env = make_world(cfg.env, cfg.obs, load_assets(cfg.objects), seed=0)
    env.reset()
    low, high = env.physics.model.actuator_ctrlrange.T
    pose = low + np.linspace(-0.2, 1.2, 30) * (high - low)
    assert np.array_equal(env.task.action_towards_ctrl(pose), env.task.action_from_ctrl(pose))


def test_an_unknown_action_mode_fails_at_start_naming_the_field():
    with pytest.raises(Exception, match="action_mode"):
        compose_config("env.action_mode=delta")


def test_only_the_active_object_collides_and_inactive_ones_skip_the_broadphase(world_all):
    env = world_all
    physics = env.physics
    objects = env.task.objects
    for index in (0, 7, 26):
        env.task.select_next_episode(index, 0.0)
        env.reset()
        # Pushed 1 cm into the table, every object of the set would touch it if it took part in collisions.
        joint = physics.bind(objects._free_joint())
        joint.qpos[2] -= 0.01
        physics.forward()
        contact_geoms = physics.data.contact.geom[: physics.data.ncon].ravel()
        active = set(objects.geom_ids(physics).tolist())
        touching = set(contact_geoms.tolist()) & set(objects.all_geom_ids(physics).tolist())
        assert touching and touching <= active, objects.names[index]
        shape_bodies = physics.model.geom_bodyid[objects.all_geom_ids(physics)]
        active_body = physics.model.geom_bodyid[objects.geom_ids(physics)][0]
        for body in set(shape_bodies.tolist()) - {active_body}:
            assert physics.model.body_contype[body] == 0 and physics.model.body_conaffinity[body] == 0


def test_contact_solver_comes_from_the_config():
    def solver_of(*overrides):
        cfg = compose_config("objects=quick", *overrides)
        env = make_world(cfg.env, cfg.obs, load_assets(cfg.objects), seed=0)
        opt = env.physics.model.opt
        return int(opt.cone), float(opt.impratio), int(opt.noslip_iterations)

    assert solver_of() == (0, 1.0, 20)  # DAPG's: pyramidal, conf/env/adroit_table.yaml
    elliptic = ("env.physics.cone=elliptic", "env.physics.impratio=10", "env.physics.noslip_iterations=0")
    assert solver_of(*elliptic) == (1, 10.0, 0)


def test_contact_flags_agree_with_a_classification_of_the_contact_array(world_all):
    """The flags come from MuJoCo's contact sensors; here they are checked against the contacts themselves."""
    env = world_all
    physics, model = env.physics, env.physics.model
    hand_root = physics.bind(env.task.hand.root_body).element_id
    hand_bodies = {b for b in range(model.nbody) if hand_root in _ancestors(model, b)}
    table = set(physics.bind(env.task.arena.table_geoms).element_id.tolist())
    rng = np.random.default_rng(1)
    seen = np.zeros(3, int)
    for index in range(0, 27, 3):
        env.task.select_next_episode(index, None)
        env.reset()
        active = set(env.task.objects.geom_ids(physics).tolist())
        for _ in range(120):
            env.step(rng.uniform(-1, 1, 30))
            kinds = [
                ("hand" if model.geom_bodyid[g] in hand_bodies else "object" if g in active else "table" if g in table else "other")
                for g in physics.data.contact.geom[: physics.data.ncon].ravel()
            ]
            pairs = {frozenset(kinds[i : i + 2]) for i in range(0, len(kinds), 2)}
            expected = [frozenset(p) in pairs for p in (("hand", "object"), ("object", "table"), ("hand", "table"))]
            q = env.task.quantities
            assert [q.hand_object_contact, q.object_table_contact, q.hand_table_contact] == expected
            seen += expected
    assert (seen > 0).all(), seen  # every flag was exercised


def _ancestors(model, body: int) -> set[int]:
    chain = {body}
    while body:
        body = model.body_parentid[body]
        chain.add(body)
    return chain
