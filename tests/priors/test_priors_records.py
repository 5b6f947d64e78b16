import json
import math
import pickle

import numpy as np
import pytest

from dexvip.priors.keypoints import SMPLX_TO_MEDIAPIPE, canonicalise, mirror
from dexvip.priors.records import (
    HandPoseRecord,
    InputError,
    load_records,
    read_frankmocap_file,
    read_keypoint_file,
    save_records,
)


def test_npy_reader_keeps_frames_and_leaves_out_nan_frames(tmp_path, sample_hand):
    poses = np.stack([sample_hand, sample_hand * 1.1, np.full((21, 3), np.nan)])
    path = tmp_path / "mug" / "clip.npy"
    path.parent.mkdir()
    np.save(path, poses)
    skipped = []
    records = read_keypoint_file(path, "mug", skipped_frames=skipped)
    assert [r.frame for r in records] == [0, 1]
    assert skipped == ["frame 2"]
    np.testing.assert_allclose(records[1].keypoints, sample_hand * 1.1)
    assert records[0].object_name == "mug" and records[0].source == str(path) and math.isnan(records[0].confidence)


def test_json_reader_takes_handedness_confidence_and_frames(tmp_path, sample_hand):
    path = tmp_path / "left.json"
    left = mirror(sample_hand)
    path.write_text(json.dumps({"keypoints": left.tolist(), "handedness": "left", "confidence": 0.9,
                                "frames": [42]}))
    with pytest.raises(InputError, match="only a left hand"):
        read_keypoint_file(path, "cup")
    (record,) = read_keypoint_file(path, "cup", mirror_left=True)
    assert record.mirrored and record.frame == 42 and record.confidence == pytest.approx(0.9)
    np.testing.assert_allclose(canonicalise(record.keypoints), canonicalise(sample_hand), atol=1e-12)


@pytest.mark.parametrize("content, message", [
    (b"\x93NUMPY garbage", "unreadable .npy"),
    (None, "expected keypoints of shape"),
])
def test_corrupt_npy_gives_one_line_naming_the_file(tmp_path, content, message):
    path = tmp_path / "bad.npy"
    if content is None:
        np.save(path, np.zeros((20, 3)))
    else:
        path.write_bytes(content)
    with pytest.raises(InputError, match=message) as error:
        read_keypoint_file(path, "cup")
    assert str(path) in str(error.value) and "\n" not in str(error.value)


def test_corrupt_json_is_refused(tmp_path):
    path = tmp_path / "bad.json"
    path.write_text('{"keypoints": [[0, 0')
    with pytest.raises(InputError, match="unreadable JSON"):
        read_keypoint_file(path, "cup")


def _frankmocap_pickle(path, right=None, left=None, image=False):
    key = "pred_joints_img" if image else "pred_joints_smpl"
    person = {"right_hand": None if right is None else {key: right.astype(np.float32), "pred_camera": np.ones(3)},
              "left_hand": None if left is None else {key: left.astype(np.float32)}}
    with open(path, "wb") as stream:
        pickle.dump({"demo_type": "hand", "pred_output_list": [person], "image_path": "x.jpg"}, stream)


def test_frankmocap_right_hand_in_either_joint_order(tmp_path, sample_hand):
    path = tmp_path / "00017_prediction_result.pkl"
    _frankmocap_pickle(path, right=sample_hand)
    (record,) = read_frankmocap_file(path, "pan")
    assert record.frame == 17 and math.isnan(record.confidence)
    np.testing.assert_allclose(record.keypoints, sample_hand, atol=1e-6)
    # The same hand given in SMPL-X's joint order is converted back to the MediaPipe order.
    smplx = np.empty_like(sample_hand)
    smplx[list(SMPLX_TO_MEDIAPIPE)] = sample_hand
    _frankmocap_pickle(path, right=smplx)
    (record,) = read_frankmocap_file(path, "pan", joint_order="smplx")
    np.testing.assert_allclose(record.keypoints, sample_hand, atol=1e-6)


def test_frankmocap_image_joints_are_scaled_to_the_palm_length(tmp_path, sample_hand):
    path = tmp_path / "3.pkl"
    _frankmocap_pickle(path, right=sample_hand * 2000.0 + 300.0, image=True)
    with pytest.raises(InputError, match="no palm length"):
        read_frankmocap_file(path, "pan")
    palm = float(np.linalg.norm(sample_hand[9] - sample_hand[0]))
    (record,) = read_frankmocap_file(path, "pan", palm_length_m=palm)
    np.testing.assert_allclose(record.keypoints, sample_hand - sample_hand[0], atol=1e-5)


def test_frankmocap_left_only_and_malicious_pickles_are_refused(tmp_path, sample_hand):
    path = tmp_path / "left.pkl"
    _frankmocap_pickle(path, left=mirror(sample_hand))
    with pytest.raises(InputError, match="only a left hand"):
        read_frankmocap_file(path, "pan")
    assert read_frankmocap_file(path, "pan", mirror_left=True)[0].mirrored

    class Payload:
        def __reduce__(self):
            return (print, ("pwned",))

    evil = tmp_path / "evil.pkl"
    evil.write_bytes(pickle.dumps({"pred_output_list": [Payload()]}))
    with pytest.raises(InputError, match="refusing to unpickle builtins.print"):
        read_frankmocap_file(evil, "pan")


def test_records_file_round_trips(tmp_path, sample_hand):
    records = [HandPoseRecord(sample_hand, "a.mp4", 3, 0.75, "mug"),
               HandPoseRecord(sample_hand * 0.9, "b.json", 0, math.nan, "pan", mirrored=True)]
    path = save_records(tmp_path / "r.npz", records, {"synthetic": False})
    loaded = load_records(path)
    assert loaded.metadata["synthetic"] is False
    assert [(r.source, r.frame, r.object_name, r.mirrored) for r in loaded.records] == \
        [("a.mp4", 3, "mug", False), ("b.json", 0, "pan", True)]
    assert loaded.records[0].confidence == pytest.approx(0.75) and math.isnan(loaded.records[1].confidence)
    np.testing.assert_allclose(loaded.records[1].keypoints, sample_hand * 0.9, atol=1e-6)
    (tmp_path / "broken.npz").write_bytes(b"PK\x03\x04 not a zip")
    with pytest.raises(InputError, match="not a records file"):
        load_records(tmp_path / "broken.npz")
