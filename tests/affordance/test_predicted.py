"""``obs.affordance=predicted``: the points a predicted mask gives the episode, and a run that uses a model."""

from __future__ import annotations

import json

import numpy as np
import pytest
from scipy.spatial.distance import cdist

from dexvip.affordance.model import AffordanceUNet, save_model
from dexvip.sim.world import load_assets, make_world
from tests.conftest import compose_config, requires_render
from tests.train.test_train import train

OBJECTS = ("objects.set=null", "objects.names=[pan_standin]")


@requires_render
def test_back_projection_inverts_the_projection():
    cfg = compose_config("obs=visual", *OBJECTS)
    env = make_world(cfg.env, cfg.obs, load_assets(cfg.objects), seed=0)
    env.reset()
    vision, physics = env.task.vision, env.physics
    rows, cols = np.meshgrid(np.arange(0, 64, 7), np.arange(0, 64, 5), indexing="ij")
    points = vision.back_project(physics, rows.ravel(), cols.ravel(), np.linspace(0.2, 1.5, rows.size))
    back_rows, back_cols, visible = vision.project(physics, points)
    assert visible.all()
    np.testing.assert_array_equal(back_rows, rows.ravel())
    np.testing.assert_array_equal(back_cols, cols.ravel())


@requires_render
def test_the_episode_tracks_points_of_the_predicted_mask_and_the_metrics_keep_the_objects_own():
    cfg = compose_config("obs=visual", *OBJECTS)
    assets = load_assets(cfg.objects)
    calls = []

    def silhouette():
        task = env.task
        return task.vision.region_mask(env.physics, task.objects.geom_ids(env.physics))[0] > 0

    def object_silhouette(rgb, depth):
        # A stand-in model: the whole object as the world renders it (not its affordance region).
        calls.append((rgb.shape, depth.shape))
        return silhouette()

    env = make_world(cfg.env, cfg.obs, assets, seed=0, affordance_predictor=object_silhouette)
    renders = []
    update = env.task.vision.update
    env.task.vision.update = lambda *args: (renders.append(1), update(*args))
    env.task.select_next_episode(0, 0.3)
    observation = env.reset().observation
    task, physics = env.task, env.physics
    assert calls == [((3, 64, 64), (1, 64, 64))], "the model sees the reset's frame once"
    assert len(renders) == 1, "the reset renders once; the predicted points are only splatted into its frame"
    # The same frame as a fresh render of the reset's state with the predicted points (the plain path).
    update(physics, task.quantities.aff_points)
    for key, image in (("rgb", task.vision.rgb), ("depth", task.vision.depth), ("aff_map", task.vision.affordance_map)):
        np.testing.assert_array_equal(observation[key], image)
    q = task.quantities
    mask = silhouette()
    rows, cols, visible = task.vision.project(physics, q.aff_points)
    assert visible.all() and mask[rows, cols].all(), "the tracked points lie in the predicted mask"
    own = task.objects.affordance_points_local() @ physics.bind(task.objects.body).xmat.reshape(3, 3).T + q.object_pos
    assert not np.allclose(q.aff_points, own)
    np.testing.assert_allclose(q.hand_aff_dist, cdist(q.hand_points, q.aff_points))
    np.testing.assert_allclose(q.true_hand_aff_dist, cdist(q.hand_points, own))
    # The map the policy sees splats the predicted points.
    assert observation["aff_map"][0, rows, cols].all()
    # Tracked: the points keep their place on the object as it moves.
    local = (q.aff_points - q.object_pos) @ physics.bind(task.objects.body).xmat.reshape(3, 3)
    for _ in range(30):
        env.step(np.full(30, 0.3))
    q = task.quantities
    np.testing.assert_allclose((q.aff_points - q.object_pos) @ physics.bind(task.objects.body).xmat.reshape(3, 3),
                               local, atol=1e-9)
    assert len(calls) == 1


@requires_render
@pytest.mark.slow
def test_a_visual_run_trains_and_evaluates_with_a_predicted_affordance(tmp_path):
    model = tmp_path / "model.pt"
    save_model(AffordanceUNet([4, 8], 2.0), model, {})
    result = train(f"hydra.run.dir={tmp_path / 'run'}", "obs=visual", "obs.affordance=predicted",
                   f"obs.affordance_model={model}", "collector.total_frames=400", timeout=300)
    assert result.returncode == 0, result.stderr[-2000:]
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert summary["frames"] == 400


@pytest.mark.slow
def test_predicted_needs_a_camera_and_a_model_file(tmp_path):
    done = train("obs.affordance=predicted")
    assert done.returncode != 0 and "obs.affordance=predicted: obs=state has no camera" in done.stderr
    done = train("obs=visual", "obs.affordance=predicted", f"obs.affordance_model={tmp_path}/none.pt")
    assert done.returncode != 0 and f"obs.affordance_model={tmp_path}/none.pt: no such file" in done.stderr
    assert "Traceback" not in done.stderr
