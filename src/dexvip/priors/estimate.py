"""Hand poses from images, videos, keypoint files and FrankMocap predictions.

Images and videos go through MediaPipe Hands (the optional ``[video]`` extra, imported only when needed; it
ships its models and runs offline): its 21 world landmarks are metric (metres, origin near the hand's centre).
MediaPipe labels handedness as if the image were mirrored (a selfie camera); for ordinary footage
(``selfie=False``) the labels are swapped back. Per image or video frame the most confident right hand is
kept; a frame with only left hands is skipped unless ``mirror_left`` mirrors the most confident one. The
detection confidence is MediaPipe's handedness score. Videos are read with OpenCV (installed with MediaPipe),
every ``stride``-th frame from the first; a video is tracked (MediaPipe's video mode), an image is not.

:func:`collect_records` walks files and folders and dispatches by suffix; a bad item gives one message in the
:class:`~dexvip.priors.io.Summary` and the rest carries on.
"""

from __future__ import annotations

import dataclasses
import os
import warnings
from collections.abc import Iterable
from pathlib import Path

import numpy as np

from dexvip.priors.io import Summary
from dexvip.priors.keypoints import mirror
from dexvip.priors.records import HandPoseRecord, InputError, read_frankmocap_file, read_keypoint_file

IMAGE_SUFFIXES = frozenset({".jpg", ".jpeg", ".png", ".bmp", ".webp", ".tif", ".tiff"})
VIDEO_SUFFIXES = frozenset({".mp4", ".avi", ".mov", ".mkv", ".webm", ".m4v"})
KEYPOINT_SUFFIXES = frozenset({".npy", ".json"})
FRANKMOCAP_SUFFIXES = frozenset({".pkl"})

_VIDEO_EXTRA = "hand-pose estimation from images and videos needs MediaPipe: pip install 'dexvip[video]'"


class EstimatorUnavailable(RuntimeError):
    """MediaPipe (or OpenCV, which it brings) is not installed."""


def _mediapipe_hands():
    try:
        from mediapipe.python.solutions import hands
    except ImportError:
        raise EstimatorUnavailable(_VIDEO_EXTRA) from None
    return hands


def _cv2():
    try:
        import cv2
    except ImportError:
        raise EstimatorUnavailable(_VIDEO_EXTRA) from None
    return cv2


def mediapipe_available() -> bool:
    try:
        _mediapipe_hands()
        _cv2()
    except EstimatorUnavailable:
        return False
    return True


@dataclasses.dataclass(frozen=True)
class EstimationOptions:
    """How images and videos are read; see the module docstring."""

    stride: int = 1
    max_frames: int | None = None
    selfie: bool = False
    mirror_left: bool = False
    model_complexity: int = 1
    min_detection_confidence: float = 0.5
    frankmocap_joint_order: str = "openpose"
    palm_length_m: float | None = None


class MediaPipeEstimator:
    """MediaPipe Hands on images and videos, producing :class:`HandPoseRecord` objects."""

    def __init__(self, options: EstimationOptions):
        if options.stride < 1:
            raise ValueError(f"stride must be at least 1, got {options.stride}")
        self.options = options
        self._hands = _mediapipe_hands()
        self._cv2 = _cv2()

    def _solution(self, video: bool):
        return self._hands.Hands(static_image_mode=not video, max_num_hands=2,
                                 model_complexity=self.options.model_complexity,
                                 min_detection_confidence=self.options.min_detection_confidence)

    @staticmethod
    def _process(solution, rgb: np.ndarray):
        with warnings.catch_warnings():
            # mediapipe 0.10.14 calls a protobuf API that protobuf 4 deprecates, once per frame.
            warnings.filterwarnings("ignore", message="SymbolDatabase.GetPrototype", category=UserWarning)
            return solution.process(rgb)

    def _pick(self, result) -> tuple[np.ndarray, float, bool] | str:
        """(keypoints, confidence, mirrored) of the hand to keep, or the reason there is none."""
        if not result.multi_hand_world_landmarks:
            return "no hand detected"
        right, left = [], []
        for landmarks, handedness in zip(result.multi_hand_world_landmarks, result.multi_handedness):
            label = handedness.classification[0].label
            score = float(handedness.classification[0].score)
            is_right = (label == "Right") if self.options.selfie else (label == "Left")
            points = np.array([[p.x, p.y, p.z] for p in landmarks.landmark], dtype=np.float64)
            (right if is_right else left).append((score, points))
        if right:
            score, points = max(right, key=lambda item: item[0])
            return points, score, False
        if self.options.mirror_left:
            score, points = max(left, key=lambda item: item[0])
            return mirror(points), score, True
        return "only a left hand"

    def image(self, path: Path, object_name: str) -> HandPoseRecord:
        rgb = self._read_image(path)
        with self._solution(video=False) as solution:
            picked = self._pick(self._process(solution, rgb))
        if isinstance(picked, str):
            raise InputError(f"{path}: {picked}")
        keypoints, score, mirrored = picked
        return HandPoseRecord(keypoints, str(path), 0, score, object_name, mirrored)

    def _read_image(self, path: Path) -> np.ndarray:
        bgr = self._cv2.imread(str(path), self._cv2.IMREAD_COLOR)
        if bgr is None:
            raise InputError(f"{path}: cannot read the image")
        return self._cv2.cvtColor(bgr, self._cv2.COLOR_BGR2RGB)

    def video(self, path: Path, object_name: str) -> tuple[list[HandPoseRecord], dict[str, int]]:
        """Records of the sampled frames with a right hand, and the count of sampled frames per outcome."""
        cv2 = self._cv2
        capture = cv2.VideoCapture(str(path))
        if not capture.isOpened():
            raise InputError(f"{path}: cannot open the video")
        stride, max_frames = self.options.stride, self.options.max_frames
        records: list[HandPoseRecord] = []
        outcomes = {"right hand": 0, "no hand detected": 0, "only a left hand": 0}
        index = sampled = 0
        try:
            with self._solution(video=True) as solution:
                while (max_frames is None or sampled < max_frames) and capture.grab():
                    if index % stride == 0:
                        ok, bgr = capture.retrieve()
                        if not ok:
                            break
                        sampled += 1
                        picked = self._pick(self._process(solution, cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)))
                        if isinstance(picked, str):
                            outcomes[picked] += 1
                        else:
                            keypoints, score, mirrored = picked
                            records.append(HandPoseRecord(keypoints, str(path), index, score, object_name, mirrored))
                            outcomes["right hand"] += 1
                    index += 1
        finally:
            capture.release()
        if sampled == 0:
            raise InputError(f"{path}: no frame could be decoded")
        if not records:
            raise InputError(f"{path}: no right hand in any of {sampled} sampled frames "
                             f"({outcomes['no hand detected']} without a hand, "
                             f"{outcomes['only a left hand']} with only a left hand)")
        return records, outcomes


def expand_inputs(inputs: Iterable[str | os.PathLike]) -> list[Path]:
    """Files named, and the files under folders named (recursively, sorted); missing paths are kept
    so that :func:`collect_records` reports them."""
    paths: list[Path] = []
    for item in inputs:
        path = Path(item)
        if path.is_dir():
            paths.extend(sorted(p for p in path.rglob("*") if p.is_file() and not p.name.startswith(".")))
        else:
            paths.append(path)
    return paths


def collect_records(inputs: Iterable[str | os.PathLike], options: EstimationOptions, summary: Summary,
                    object_name: str | None = None) -> list[HandPoseRecord]:
    """Hand-pose records from files and folders (images, videos, .npy/.json keypoints, FrankMocap .pkl).

    ``object_name``: the object grasped in every input; when None, each file's parent folder name.
    """
    estimator: MediaPipeEstimator | None = None
    records: list[HandPoseRecord] = []
    for path in expand_inputs(inputs):
        suffix = path.suffix.lower()
        name = object_name or path.parent.name
        try:
            if not path.exists():
                raise InputError(f"{path}: no such file or folder")
            if suffix in KEYPOINT_SUFFIXES:
                skipped_frames: list[str] = []
                found = read_keypoint_file(path, name, options.mirror_left, skipped_frames)
                if skipped_frames:
                    summary.note(f"{path}: {len(skipped_frames)} frames without finite keypoints left out")
            elif suffix in FRANKMOCAP_SUFFIXES:
                found = read_frankmocap_file(path, name, options.mirror_left, options.frankmocap_joint_order,
                                             options.palm_length_m)
            elif suffix in IMAGE_SUFFIXES or suffix in VIDEO_SUFFIXES:
                if estimator is None:
                    estimator = MediaPipeEstimator(options)
                if suffix in IMAGE_SUFFIXES:
                    found = [estimator.image(path, name)]
                else:
                    found, outcomes = estimator.video(path, name)
                    summary.note(f"{path}: right hand in {outcomes['right hand']} of {sum(outcomes.values())} "
                                 f"sampled frames (stride {options.stride})")
            else:
                raise InputError(f"{path}: unsupported file type '{suffix or path.name}'")
        except InputError as error:
            summary.skip(str(path), str(error).removeprefix(f"{path}: "))
            continue
        except EstimatorUnavailable as error:
            summary.skip(str(path), str(error))
            continue
        records.extend(found)
        summary.ok()
    return records
