"""The CLI end to end: keypoint folder → estimate → build → priors file → tsne; and the real video."""

import json

import numpy as np
import pytest
from conftest import ASSETS, HUMAN_HAND_DIR

from dexvip.priors.__main__ import main
from dexvip.priors.bank import GRASP_TEMPLATES, hand_keypoints
from dexvip.priors.estimate import mediapipe_available
from dexvip.priors.keypoints import mirror
from dexvip.priors.priors_file import load_priors
from dexvip.priors.records import load_records


def _folder_of_keypoint_files(root, human_hand):
    rng = np.random.default_rng(0)

    def pose(grasp):
        angles = {k: tuple(np.add(v, rng.normal(0, 3, len(v)))) for k, v in GRASP_TEMPLATES[grasp].items()}
        return hand_keypoints(human_hand, angles) + rng.normal(0, 0.0003, (21, 3))

    for name, grasp in (("mug", "small_wrap"), ("apple", "spherical")):
        folder = root / name
        folder.mkdir(parents=True)
        for i in range(5):
            np.save(folder / f"{i}.npy", pose(grasp))
        np.save(folder / "outlier.npy", pose("index_pointing"))
    # A video-like sequence in one .npy, a JSON pose, and the bad items.
    np.save(root / "mug" / "clip.npy", np.stack([pose("small_wrap") for _ in range(3)]))
    (root / "apple" / "pose.json").write_text(json.dumps({"keypoints": pose("spherical").tolist(), "confidence": 0.8}))
    (root / "apple" / "left.json").write_text(json.dumps({"keypoints": mirror(pose("spherical")).tolist(),
                                                          "handedness": "left"}))
    (root / "mug" / "corrupt.npy").write_bytes(b"\x93NUMPY\x01\x00garbage")
    (root / "pan").mkdir()
    for i in range(2):
        np.save(root / "pan" / f"{i}.npy", pose("small_wrap"))


def test_cli_on_a_folder_of_keypoint_files(tmp_path, human_hand, capsys):
    _folder_of_keypoint_files(tmp_path / "kp", human_hand)
    records_path, priors_path, poses_path = tmp_path / "r.npz", tmp_path / "priors.json", tmp_path / "poses.npz"
    assert main(["estimate", str(tmp_path / "kp"), "--out", str(records_path)]) == 0
    out = capsys.readouterr().out
    assert "skipped" in out and "corrupt.npy: unreadable .npy file" in out
    assert "left.json: only a left hand" in out
    assert "estimate: processed 16, skipped 2" in out and "wrote 18 records" in out
    records = load_records(records_path)
    assert records.metadata["synthetic"] is False
    assert {name: len(group) for name, group in records.by_object().items()} == {"apple": 7, "mug": 9, "pan": 2}

    assert main(["build", str(records_path), "--out", str(priors_path), "--poses", str(poses_path)]) == 0
    out = capsys.readouterr().out
    assert "skipped object pan: fewer than 3 poses (2)" in out
    priors = load_priors(priors_path)
    assert set(priors.object_names) == {"apple", "mug"} and priors.skipped == {"pan": "fewer than 3 poses (2)"}
    mug = priors.objects["mug"]
    assert mug.num_poses == 9 and mug.cluster_sizes[0] == 8
    assert "outlier" not in mug.medoid_source["source"]
    assert {s["source"].rsplit("/", 1)[-1] for s in mug.sources if s["cluster"] != 0} == {"outlier.npy"}
    assert priors.target_pose("mug").shape == (30,)
    assert priors.build["synthetic"] is False and priors.build["retarget_method"] == "optimisation"

    png = tmp_path / "tsne.png"
    assert main(["tsne", str(poses_path), "--out", str(png), "--perplexity", "5"]) == 0
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_cli_keeps_existing_output_when_nothing_is_usable(tmp_path, capsys):
    priors_path = tmp_path / "priors.json"
    priors_path.write_text("previous content")
    (tmp_path / "bad.npz").write_bytes(b"not a records file")
    assert main(["build", str(tmp_path / "bad.npz"), "--out", str(priors_path), "--poses", ""]) == 1
    assert priors_path.read_text() == "previous content"
    captured = capsys.readouterr()
    assert "skipped" in captured.out and "error: no object has a prior" in captured.err
    assert main(["estimate", str(tmp_path / "nothing_here"), "--out", str(tmp_path / "r.npz")]) == 1
    assert not (tmp_path / "r.npz").exists()


def test_cli_bank_regenerates_the_bundled_bank(tmp_path):
    out = tmp_path / "bank.npz"
    assert main(["bank", "--out", str(out), "--human-hand", str(ASSETS / "human_hand.json"),
                 "--objects", "scissors", "wrench"]) == 0
    generated = load_records(out).by_object()
    bundled = load_records(ASSETS / "pose_bank.npz").by_object()
    for name in ("scissors", "wrench"):
        np.testing.assert_array_equal([r.keypoints for r in generated[name]], [r.keypoints for r in bundled[name]])


@pytest.mark.skipif(not mediapipe_available(), reason="mediapipe ([video] extra) not installed")
def test_cli_on_the_real_video(tmp_path, capsys):
    video = HUMAN_HAND_DIR / "video_right_hand.mp4"
    if not video.is_file():
        pytest.skip(f"real hand video absent ({video})")
    records_path = tmp_path / "video.npz"
    assert main(["estimate", str(video), "--object", "hand", "--stride", "30", "--out", str(records_path)]) == 0
    assert "right hand in 21 of 21 sampled frames (stride 30)" in capsys.readouterr().out
    records = load_records(records_path).records
    assert [r.frame for r in records] == list(range(0, 621, 30)) and all(r.object_name == "hand" for r in records)
    priors_path = tmp_path / "priors.json"
    assert main(["build", str(records_path), "--out", str(priors_path), "--poses", "", "--k", "2"]) == 0
    prior = load_priors(priors_path).objects["hand"]
    assert prior.k == 2 and sum(prior.cluster_sizes) == 21
    assert prior.medoid_source["source"] == str(video)
