"""MediaPipe on the real video against the reference keypoints (skipped without mediapipe or the data).

Measured (mediapipe 0.10.14, model complexity 1): every sampled frame has a right hand. Every 10th frame,
tracked: per-frame mean keypoint distance after canonicalisation 3.1 mm on average (95th percentile 7.3 mm,
max 10.3 mm), bone lengths within 1.4 mm on average. Every frame (as the reference was made): 0.3 mm mean,
1.8 mm max over points.
"""

import numpy as np
import pytest
from conftest import HUMAN_HAND_DIR

from dexvip.priors.estimate import EstimationOptions, MediaPipeEstimator, collect_records, mediapipe_available
from dexvip.priors.io import Summary
from dexvip.priors.keypoints import bone_lengths, canonicalise

VIDEO = HUMAN_HAND_DIR / "video_right_hand.mp4"

needs_mediapipe = pytest.mark.skipif(not mediapipe_available(), reason="mediapipe ([video] extra) not installed")


@pytest.fixture(scope="module")
def video():
    if not VIDEO.is_file():
        pytest.skip(f"real hand video absent ({VIDEO})")
    return VIDEO


def _errors(records, reference):
    frames = np.array([r.frame for r in records])
    ours = np.array([canonicalise(r.keypoints) for r in records])
    theirs = np.array([canonicalise(reference[f]) for f in frames])
    point_error = np.linalg.norm(ours - theirs, axis=-1)
    bone_error = np.abs(bone_lengths(ours) - bone_lengths(theirs))
    return point_error, bone_error


@needs_mediapipe
def test_video_keypoints_match_the_reference_at_stride_10(video, real_keypoints):
    estimator = MediaPipeEstimator(EstimationOptions(stride=10))
    records, outcomes = estimator.video(video, "hand")
    assert outcomes["right hand"] == 63 and len(records) == 63  # frames 0, 10, ..., 620: all detected
    assert [r.frame for r in records] == list(range(0, 621, 10))
    assert all(0.5 < r.confidence <= 1.0 and not r.mirrored for r in records)
    point_error, bone_error = _errors(records, real_keypoints)
    assert point_error.mean() < 0.005          # measured 3.1 mm
    assert point_error.mean(axis=1).max() < 0.015  # measured 10.3 mm
    assert bone_error.mean() < 0.003           # measured 1.4 mm


@needs_mediapipe
def test_every_frame_reproduces_the_reference(video, real_keypoints):
    records, _ = MediaPipeEstimator(EstimationOptions(stride=1, max_frames=15)).video(video, "hand")
    assert [r.frame for r in records] == list(range(15))
    point_error, _ = _errors(records, real_keypoints)
    assert point_error.mean() < 0.001 and point_error.max() < 0.004  # measured 0.3 mm, 1.8 mm


@needs_mediapipe
def test_bad_images_and_videos_are_skipped_with_one_message_each(tmp_path, video):
    import cv2

    (tmp_path / "wall.png").write_bytes(cv2.imencode(".png", np.full((240, 320, 3), 127, np.uint8))[1].tobytes())
    (tmp_path / "broken.mp4").write_bytes(b"this is not a video")
    (tmp_path / "broken.jpg").write_bytes(b"nor an image")
    (tmp_path / "notes.txt").write_text("hello")
    messages = []
    summary = Summary("estimate", messages.append)
    records = collect_records([tmp_path, tmp_path / "missing.mp4"], EstimationOptions(stride=60), summary)
    assert records == []
    reasons = dict(summary.skipped)
    assert reasons[str(tmp_path / "wall.png")] == "no hand detected"
    assert reasons[str(tmp_path / "broken.mp4")] == "cannot open the video"
    assert reasons[str(tmp_path / "broken.jpg")] == "cannot read the image"
    assert reasons[str(tmp_path / "notes.txt")].startswith("unsupported file type")
    assert reasons[str(tmp_path / "missing.mp4")] == "no such file or folder"
    assert len([m for m in messages if m.startswith("skipped")]) == 5
    assert summary.text().startswith("estimate: processed 0, skipped 5")


@needs_mediapipe
def test_a_left_hand_is_skipped_or_mirrored(tmp_path, video):
    import cv2

    capture = cv2.VideoCapture(str(video))
    ok, frame = capture.read()
    capture.release()
    assert ok
    flipped = tmp_path / "left.png"  # the right hand seen in a mirror is a left hand
    cv2.imwrite(str(flipped), frame[:, ::-1])
    summary = Summary("estimate", None)
    assert collect_records([flipped], EstimationOptions(), summary, "mug") == []
    assert summary.skipped == [(str(flipped), "only a left hand")]
    (record,) = collect_records([flipped], EstimationOptions(mirror_left=True), Summary("estimate", None), "mug")
    assert record.mirrored and record.object_name == "mug"


def test_without_mediapipe_images_are_skipped_with_one_line_and_keypoint_files_still_work(tmp_path, monkeypatch,
                                                                                   sample_hand, capsys):
    import sys

    from dexvip.priors.__main__ import main

    for module in ("mediapipe", "mediapipe.python", "mediapipe.python.solutions"):
        monkeypatch.setitem(sys.modules, module, None)
    assert not mediapipe_available()
    np.save(tmp_path / "pose.npy", sample_hand)
    (tmp_path / "frame.jpg").write_bytes(b"\xff\xd8 a jpeg")
    assert main(["estimate", str(tmp_path / "pose.npy"), "--object", "cup", "--out", str(tmp_path / "r.npz")]) == 0
    assert main(["estimate", str(tmp_path / "frame.jpg"), "--out", str(tmp_path / "s.npz")]) == 1
    captured = capsys.readouterr()
    assert (f"skipped {tmp_path / 'frame.jpg'}: hand-pose estimation from images and videos needs MediaPipe: "
            "pip install 'dexvip[video]'") in captured.out
    assert captured.err.strip() == (f"error: no hand poses found ({tmp_path / 'frame.jpg'}: hand-pose estimation from "
                                    f"images and videos needs MediaPipe: pip install 'dexvip[video]'); "
                                    f"{tmp_path / 's.npz'} not written")
