"""The affordance dataset's masks, its determinism, the network's training and the command's one-line errors."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest
from hydra import compose, initialize_config_dir
from scipy.ndimage import binary_dilation

from dexvip import paths
from dexvip.affordance.__main__ import AffordanceRunConfig
from dexvip.affordance.dataset import DatasetSettings, generate, load_dataset, save_dataset
from dexvip.affordance.model import save_model
from dexvip.affordance.training import TrainSettings, per_object_iou, predict, train_model, training_indices
from dexvip.cli import register_schemas
from tests.conftest import requires_render

OBJECTS = ["objects.set=null", "objects.names=[pan_standin,hammer_standin]"]


def affordance_config(*overrides: str):
    register_schemas({"affordance_schema": AffordanceRunConfig})
    with initialize_config_dir(config_dir=str(paths.conf_dir()), version_base="1.3"):
        return compose("affordance", overrides=list(overrides))


def tiny_dataset(seed: int = 0, yaws: int = 4) -> dict:
    cfg = affordance_config(*OBJECTS)
    return generate(cfg.env, cfg.obs, cfg.objects, DatasetSettings(yaws, (1.0,), 0.03), seed)


@requires_render
def test_the_mask_holds_the_visible_affordance_points_and_only_the_object():
    from dexvip.sim.world import load_assets, make_world

    cfg = affordance_config(*OBJECTS)
    assets = load_assets(cfg.objects)
    env = make_world(cfg.env, cfg.obs, assets, seed=0)
    task, physics = env.task, env.physics
    checked = 0
    for index, asset in enumerate(assets):
        for yaw in np.linspace(0.0, np.pi, 6, endpoint=False):
            task.select_next_episode(index, yaw)
            env.reset()
            vision = task.vision
            mask = vision.region_mask(physics, task.objects.geom_ids(physics)[list(asset.region_pieces)])[0] > 0
            whole = vision.region_mask(physics, task.objects.geom_ids(physics))[0] > 0
            assert not (mask & ~whole).any(), "the region mask lies on the object"
            # Visible points: in the image and not behind a nearer surface other than the (translucent) hand's.
            depth = physics.render(64, 64, camera_id=vision._camera_id, depth=True,
                                   scene_option=vision.scene_without_hand())
            points = task.quantities.aff_points
            rows, cols, inside = vision.project(physics, points)
            position = physics.data.cam_xpos[vision._camera_id]
            rotation = physics.data.cam_xmat[vision._camera_id].reshape(3, 3)
            ahead = -((points - position) @ rotation)[:, 2]
            rows, cols, ahead = rows[inside], cols[inside], ahead[inside]
            visible = np.abs(depth[rows, cols] - ahead) < 0.005
            if visible.sum() < 2:
                continue
            grown = binary_dilation(mask)  # a point on the region's silhouette may fall one pixel outside it
            on_mask = grown[rows[visible], cols[visible]]
            assert on_mask.mean() >= 0.9, (asset.name, yaw, on_mask)
            checked += 1
    assert checked >= 3, "enough views with visible affordance points to test"


@requires_render
def test_the_dataset_is_deterministic_by_seed_and_round_trips(tmp_path):
    first, again, other = tiny_dataset(0, 2), tiny_dataset(0, 2), tiny_dataset(1, 2)
    for key in first:
        np.testing.assert_array_equal(first[key], again[key])
    assert not np.array_equal(first["rgb"], other["rgb"]), "the hand jitter follows the seed"
    assert first["rgb"].shape == (4, 3, 64, 64) and first["mask"].shape == (4, 1, 64, 64)
    np.testing.assert_allclose(first["yaw"], [0.0, np.pi / 2, 0.0, np.pi / 2])
    save_dataset(tmp_path / "d.npz", first, {"seed": 0})
    loaded, meta = load_dataset(tmp_path / "d.npz")
    assert meta["config"] == {"seed": 0}
    for key in first:
        np.testing.assert_array_equal(first[key], loaded[key])


@requires_render
@pytest.mark.slow
def test_training_lowers_the_loss_and_scores_by_object():
    arrays = tiny_dataset(0, 4)
    indices = training_indices(arrays, held_out_yaw_every=4)
    assert set(arrays["yaw_index"][indices]) == {1, 2, 3}
    model, losses = train_model(arrays, indices, [4, 8], 2.0, TrainSettings(8, 4, 0.01, 20.0), seed=0)
    assert losses[-1] < 0.7 * losses[0]
    predicted = predict(model, arrays["rgb"], arrays["depth"])
    assert predicted.shape == arrays["mask"].shape and predicted.dtype == bool
    scores = per_object_iou(arrays, np.arange(len(predicted)), predicted)
    assert set(scores) <= {"pan_standin", "hammer_standin"} and all(0.0 <= s <= 100.0 for s in scores.values())


def test_iou_is_pooled_over_an_objects_samples():
    mask = np.zeros((3, 1, 2, 2), np.uint8)
    mask[0, 0, 0, 0] = mask[1, 0, 0, 0] = mask[1, 0, 0, 1] = 1
    predicted = np.zeros((3, 1, 2, 2), bool)
    predicted[0, 0, 0, 0] = predicted[1, 0, 1, 1] = True
    arrays = {"mask": mask, "object_index": np.array([0, 0, 1]), "object_names": np.array(["a", "b"])}
    # a: intersection 1 over union 4 pixels; b: nothing in mask nor prediction, left out.
    assert per_object_iou(arrays, np.arange(3), predicted) == {"a": 25.0}


@pytest.mark.parametrize("args, message", [
    (["train", "dataset.path=/nonexistent/d.npz"], "affordance dataset not found: /nonexistent/d.npz"),
    (["train", "dataset.path=torn.npz"], "affordance dataset torn.npz cannot be read (BadZipFile)"),
    (["evaluate", "train.checkpoint=/nonexistent/m.pt"], "affordance model not found: /nonexistent/m.pt"),
    (["generate", "obs=state"], "obs=state: the affordance model needs a visual world"),
    (["train", "model.channels=[8,16,32,64]", "obs.image_size=36"], "obs.image_size=36: must be divisible by"),
    (["train", "train.folds=1"], "train.folds=1: must be >= 2"),
    (["score", "train.checkpoint=/nonexistent/m.pt"], "affordance model not found: /nonexistent/m.pt"),
    (["fit"], "usage: python -m dexvip.affordance generate|train|evaluate|score"),
])
@pytest.mark.slow
def test_bad_input_is_one_line(args, message, tmp_path):
    (tmp_path / "torn.npz").write_bytes(b"PK\x03\x04 not a whole zip file")
    done = subprocess.run([sys.executable, "-m", "dexvip.affordance", *args], capture_output=True, text=True,
                          cwd=tmp_path, timeout=120)
    assert done.returncode != 0
    assert message in done.stderr and "Traceback" not in done.stderr, done.stderr


@requires_render
@pytest.mark.slow
def test_score_writes_per_object_iou_of_a_model_on_a_dataset(tmp_path):
    arrays = tiny_dataset(0, 2)
    save_dataset(tmp_path / "d.npz", arrays, {})
    model, _ = train_model(arrays, np.arange(len(arrays["rgb"])), [4, 8], 2.0, TrainSettings(2, 4, 0.01, 20.0), seed=0)
    save_model(model, tmp_path / "m.pt", {})
    done = subprocess.run([sys.executable, "-m", "dexvip.affordance", "score", f"dataset.path={tmp_path / 'd.npz'}",
                           f"train.checkpoint={tmp_path / 'm.pt'}", f"out_dir={tmp_path / 'out'}"],
                          capture_output=True, text=True, cwd=tmp_path, timeout=120)
    assert done.returncode == 0, done.stderr
    results = json.loads((tmp_path / "out" / "score.json").read_text())
    expected = per_object_iou(arrays, np.arange(4), predict(model, arrays["rgb"], arrays["depth"]))
    assert results["frames"] == 4 and results["iou"] == pytest.approx(expected)
    assert done.stdout.strip().splitlines()[-1] == f"affordance iou={results['mean_iou']:.1f}"
