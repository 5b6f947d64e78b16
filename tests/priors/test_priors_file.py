import json
import math

import numpy as np
import pytest
from conftest import ASSETS

from dexvip.priors.bank import OBJECTS
from dexvip.priors.priors_file import (
    ObjectPrior,
    Priors,
    PriorsFileError,
    PriorsFileNotFound,
    load_priors,
    write_priors,
)
from dexvip.sim.adroit_model import JOINTS


def _prior(name, rng):
    return ObjectPrior(name=name, target_pose=rng.uniform(-1, 1, 30), human_keypoints=rng.normal(size=(21, 3)),
                       num_poses=7, k=2, silhouette=math.nan if name == "cup" else 0.5, cluster_sizes=(5, 2),
                       outliers=2, medoid_source={"source": "v.mp4", "frame": 4, "confidence": 0.9},
                       sources=tuple({"source": "v.mp4", "frame": i, "confidence": None, "cluster": int(i > 4)}
                                     for i in range(7)))


def test_priors_file_round_trips(tmp_path):
    rng = np.random.default_rng(0)
    priors = Priors({"mug": _prior("mug", rng), "cup": _prior("cup", rng)}, {"retarget_method": "analytic"},
                    {"pan": "fewer than 3 poses (2)"})
    path = write_priors(priors, tmp_path / "p.json")
    payload = json.loads(path.read_text())
    assert payload["version"] == 1 and list(payload["objects"]["mug"]["target_pose"]) == list(JOINTS)
    loaded = load_priors(path)
    assert loaded.object_names == ("mug", "cup") and loaded.skipped == {"pan": "fewer than 3 poses (2)"}
    np.testing.assert_allclose(loaded.target_pose("mug"), priors.objects["mug"].target_pose)
    np.testing.assert_allclose(loaded.objects["cup"].human_keypoints, priors.objects["cup"].human_keypoints,
                               atol=1e-6)
    assert math.isnan(loaded.objects["cup"].silhouette)
    assert loaded.objects["mug"].sources[6]["cluster"] == 1 and loaded.objects["mug"].cluster_sizes == (5, 2)
    # target_pose returns a copy: callers cannot change the priors.
    loaded.target_pose("mug")[:] = 0.0
    assert np.any(loaded.target_pose("mug") != 0.0)


def test_missing_object_names_object_and_file(tmp_path):
    path = write_priors(Priors({"mug": _prior("mug", np.random.default_rng(1))}, {}, {}), tmp_path / "p.json")
    with pytest.raises(PriorsFileError) as error:
        load_priors(path).target_pose("wrench")
    message = str(error.value)
    assert "'wrench'" in message and str(path) in message and "\n" not in message


@pytest.mark.parametrize("mutate, message", [
    (lambda p: p.pop("version"), "no 'version'"),
    (lambda p: p.update(version=99), "version 99"),
    (lambda p: p["objects"]["mug"]["target_pose"].pop("THJ0"), "lacks joints THJ0"),
    (lambda p: p["objects"]["mug"].pop("human_keypoints"), "objects.mug: missing or malformed"),
])
def test_bad_priors_files_give_one_line(tmp_path, mutate, message):
    path = write_priors(Priors({"mug": _prior("mug", np.random.default_rng(2))}, {}, {}), tmp_path / "p.json")
    payload = json.loads(path.read_text())
    mutate(payload)
    path.write_text(json.dumps(payload))
    with pytest.raises(PriorsFileError, match=message):
        load_priors(path)
    with pytest.raises(PriorsFileNotFound, match="not found"):
        load_priors(tmp_path / "absent.json")


def test_bundled_priors_cover_the_27_objects_within_joint_limits(adroit_hand):
    priors = load_priors(ASSETS / "priors.json")
    assert set(priors.object_names) == set(OBJECTS) and len(OBJECTS) == 27
    assert priors.build["synthetic"] is True
    low, high = adroit_hand.joint_range.T
    for name in OBJECTS:
        pose = priors.target_pose(name)
        assert pose.shape == (30,) and np.all((pose >= low - 1e-9) & (pose <= high + 1e-9))
        prior = priors.objects[name]
        assert prior.num_poses == 26 and sum(prior.cluster_sizes) == 26
        assert prior.outliers == 26 - prior.cluster_sizes[0]
    # Grasps differ: a clenched fist (mug) flexes the fingers far more than a loose fist (mouse).
    flexion = [JOINTS.index(j) for j in ("FFJ2", "FFJ1", "MFJ2", "MFJ1", "RFJ2", "RFJ1")]
    assert priors.target_pose("mug")[flexion].mean() > priors.target_pose("mouse")[flexion].mean() + 0.5
