"""Hand-pose records (one detected right hand each), the records file, and readers for keypoint files.

A record holds 21 keypoints (MediaPipe order, metres, any frame: retargeting canonicalises them), the source
file, the frame index in that source (0 for a single image or file), the estimator's detection confidence
(NaN when the estimator reports none), the object the hand grasps, and whether it was a left hand mirrored
into a right hand.

Records file (``.npz``, no pickles): arrays ``keypoints`` (N, 21, 3) float32, ``source`` (N,) str, ``frame``
(N,) int64, ``confidence`` (N,) float32, ``object`` (N,) str, ``mirrored`` (N,) bool, and ``metadata``, a JSON
string (e.g. ``{"synthetic": true, ...}`` for the generated pose bank).

Readers (each raises :class:`InputError`, a one-line message naming the file, for a file it cannot use):

- ``.npy``: (21, 3) or (N, 21, 3) float keypoints, right hand, frame = index along the first axis.
- ``.json``: the same nested lists, or an object ``{"keypoints": ..., "handedness": "right"|"left",
  "confidence": float or list, "frames": [int, ...]}`` (all but ``keypoints`` optional; default right hand).
- FrankMocap ``*.pkl`` (its ``--save_pred_pkl`` per-frame output): ``pred_output_list`` → per person
  ``right_hand`` / ``left_hand`` → ``pred_joints_smpl`` (metres, SMPL-X hand space) or, when absent,
  ``pred_joints_img`` (image pixels, rescaled to a given palm length). Frame index: the last run of digits in
  the file name (FrankMocap names frames ``00012_prediction_result.pkl``). FrankMocap reports no detection
  score: confidence is NaN. Pickles are read with an unpickler that only admits numpy arrays and plain
  containers, so a pickle cannot run code.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import pickle
import re
import zipfile
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from dexvip.errors import UserError
from dexvip.priors.io import write_with_buffer
from dexvip.priors.keypoints import (
    MIDDLE_MCP,
    NUM_KEYPOINTS,
    WRIST,
    KeypointError,
    check_keypoints,
    mirror,
    smplx_to_mediapipe,
)

RECORDS_FORMAT_VERSION = 1
FRANKMOCAP_JOINT_ORDERS = ("openpose", "smplx")


class InputError(UserError):
    """An input item (file, frame, object) that cannot be used; the message is one line naming it."""


@dataclasses.dataclass(frozen=True)
class HandPoseRecord:
    """One right hand: ``keypoints`` (21, 3) metres, MediaPipe order, in the estimator's frame."""

    keypoints: np.ndarray
    source: str
    frame: int
    confidence: float
    object_name: str
    mirrored: bool = False


@dataclasses.dataclass(frozen=True)
class RecordSet:
    """Records plus free-form metadata (JSON-serialisable), as stored in a records file."""

    records: tuple[HandPoseRecord, ...]
    metadata: dict

    def by_object(self) -> dict[str, list[HandPoseRecord]]:
        """Records grouped by object name, objects in first-seen order, records in file order."""
        grouped: dict[str, list[HandPoseRecord]] = {}
        for record in self.records:
            grouped.setdefault(record.object_name, []).append(record)
        return grouped


def save_records(path: str | os.PathLike, records: Sequence[HandPoseRecord], metadata: dict | None = None) -> Path:
    """Write a records file (compressed ``.npz``) atomically."""
    meta = {"format_version": RECORDS_FORMAT_VERSION, **(metadata or {})}
    keypoints = np.array([r.keypoints for r in records], dtype=np.float32).reshape(len(records), NUM_KEYPOINTS, 3)
    arrays = {
        "keypoints": keypoints,
        "source": np.array([r.source for r in records], dtype=str),
        "frame": np.array([r.frame for r in records], dtype=np.int64),
        "confidence": np.array([r.confidence for r in records], dtype=np.float32),
        "object": np.array([r.object_name for r in records], dtype=str),
        "mirrored": np.array([r.mirrored for r in records], dtype=bool),
        "metadata": np.array(json.dumps(meta)),
    }
    return write_with_buffer(path, lambda buffer: np.savez_compressed(buffer, **arrays))


def load_records(path: str | os.PathLike) -> RecordSet:
    """Read a records file written by :func:`save_records`; :class:`InputError` if it is not one."""
    path = Path(path)
    if not path.is_file():
        raise InputError(f"{path}: records file not found")
    try:
        with np.load(path, allow_pickle=False) as data:
            keypoints = data["keypoints"].astype(np.float64)
            sources, frames = data["source"], data["frame"]
            confidences, objects, mirrored = data["confidence"], data["object"], data["mirrored"]
            metadata = json.loads(str(data["metadata"]))
    except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile) as error:
        raise InputError(f"{path}: not a records file ({_first_line(error)})") from None
    if keypoints.ndim != 3 or keypoints.shape[1:] != (NUM_KEYPOINTS, 3):
        raise InputError(f"{path}: keypoints have shape {keypoints.shape}, expected (N, 21, 3)")
    records = tuple(
        HandPoseRecord(keypoints[i], str(sources[i]), int(frames[i]), float(confidences[i]), str(objects[i]),
                       bool(mirrored[i]))
        for i in range(len(keypoints))
    )
    return RecordSet(records, metadata)


def _first_line(error: BaseException) -> str:
    text = str(error).strip() or type(error).__name__
    return text.splitlines()[0]


def _records_from_array(array: np.ndarray, source: str, object_name: str, handedness: str, mirror_left: bool,
                        confidences: Sequence[float] | None, frames: Sequence[int] | None,
                        skipped_frames: list[str]) -> list[HandPoseRecord]:
    """Records from an (N, 21, 3) array; frames with NaN keypoints are left out and listed in skipped_frames."""
    if handedness not in ("right", "left"):
        raise InputError(f"{source}: handedness must be 'right' or 'left', got {handedness!r}")
    if handedness == "left" and not mirror_left:
        raise InputError(f"{source}: only a left hand (pass --mirror-left to mirror it into a right hand)")
    count = len(array)
    frames = list(range(count)) if frames is None else [int(f) for f in frames]
    confidences = [math.nan] * count if confidences is None else [float(c) for c in confidences]
    if len(frames) != count or len(confidences) != count:
        raise InputError(f"{source}: {count} poses but {len(frames)} frames and {len(confidences)} confidences")
    records = []
    for i in range(count):
        try:
            keypoints = check_keypoints(array[i], f"{source} frame {frames[i]}")
        except KeypointError:
            skipped_frames.append(f"frame {frames[i]}")
            continue
        if handedness == "left":
            keypoints = mirror(keypoints)
        records.append(HandPoseRecord(keypoints, source, frames[i], confidences[i], object_name,
                                      mirrored=handedness == "left"))
    return records


def _as_pose_array(raw, source: str) -> np.ndarray:
    try:
        array = np.asarray(raw, dtype=np.float64)
    except (TypeError, ValueError):
        raise InputError(f"{source}: keypoints are not a numeric array") from None
    if array.shape == (NUM_KEYPOINTS, 3):
        array = array[None]
    if array.ndim != 3 or array.shape[1:] != (NUM_KEYPOINTS, 3):
        raise InputError(f"{source}: expected keypoints of shape (21, 3) or (N, 21, 3), got {array.shape}")
    return array


def read_keypoint_file(path: str | os.PathLike, object_name: str, mirror_left: bool = False,
                       skipped_frames: list[str] | None = None) -> list[HandPoseRecord]:
    """Records of a ``.npy`` or ``.json`` keypoint file (see module docstring for the accepted layouts)."""
    path = Path(path)
    source = str(path)
    skipped = [] if skipped_frames is None else skipped_frames
    suffix = path.suffix.lower()
    if suffix == ".npy":
        try:
            raw = np.load(path, allow_pickle=False)
        except (OSError, ValueError, EOFError) as error:
            raise InputError(f"{source}: unreadable .npy file ({_first_line(error)})") from None
        array = _as_pose_array(raw, source)
        records = _records_from_array(array, source, object_name, "right", mirror_left, None, None, skipped)
    elif suffix == ".json":
        try:
            raw = json.loads(path.read_text(encoding="utf-8"))
        except (OSError, UnicodeDecodeError, json.JSONDecodeError) as error:
            raise InputError(f"{source}: unreadable JSON ({_first_line(error)})") from None
        if isinstance(raw, dict):
            if "keypoints" not in raw:
                raise InputError(f"{source}: JSON object has no 'keypoints' field")
            array = _as_pose_array(raw["keypoints"], source)
            confidence = raw.get("confidence")
            if confidence is not None and not isinstance(confidence, list):
                confidence = [confidence] * len(array)
            records = _records_from_array(array, source, object_name, str(raw.get("handedness", "right")).lower(),
                                          mirror_left, confidence, raw.get("frames"), skipped)
        else:
            array = _as_pose_array(raw, source)
            records = _records_from_array(array, source, object_name, "right", mirror_left, None, None, skipped)
    else:
        raise InputError(f"{source}: not a keypoint file (expected .npy or .json)")
    if not records:
        raise InputError(f"{source}: no finite keypoints in any frame")
    return records


class _NumpyOnlyUnpickler(pickle.Unpickler):
    """Unpickles plain containers and numpy arrays/scalars; any other class is refused."""

    _ALLOWED = {
        ("numpy.core.multiarray", "_reconstruct"), ("numpy._core.multiarray", "_reconstruct"),
        ("numpy.core.multiarray", "scalar"), ("numpy._core.multiarray", "scalar"),
        ("numpy", "ndarray"), ("numpy", "dtype"), ("collections", "OrderedDict"),
        ("builtins", "slice"), ("builtins", "complex"),
    }

    def find_class(self, module: str, name: str):
        # numpy >= 1.25 pickles dtypes as numpy.dtypes.Float64DType etc.
        if (module, name) in self._ALLOWED or module == "numpy.dtypes":
            return super().find_class(module, name)
        raise pickle.UnpicklingError(f"refusing to unpickle {module}.{name}")


_DIGITS = re.compile(r"(\d+)")


def _frame_from_name(path: Path) -> int:
    runs = _DIGITS.findall(path.stem)
    return int(runs[-1]) if runs else 0


def read_frankmocap_file(path: str | os.PathLike, object_name: str, mirror_left: bool = False,
                         joint_order: str = "openpose", palm_length_m: float | None = None) -> list[HandPoseRecord]:
    """Right-hand records of one FrankMocap prediction pickle (one per person with a usable hand).

    ``joint_order``: "openpose" for FrankMocap's released output (already MediaPipe order), "smplx" for joints
    taken straight from SMPL-X/MANO (converted with :data:`~dexvip.priors.keypoints.SMPLX_TO_MEDIAPIPE`).
    ``palm_length_m``: wrist-to-middle-knuckle length used to bring image-space joints (``pred_joints_img``,
    pixels) to metres; files with only image-space joints are refused when it is None.
    """
    path = Path(path)
    source = str(path)
    if joint_order not in FRANKMOCAP_JOINT_ORDERS:
        raise InputError(f"{source}: unknown FrankMocap joint order {joint_order!r}")
    try:
        with path.open("rb") as stream:
            data = _NumpyOnlyUnpickler(stream).load()
    except (OSError, EOFError, pickle.UnpicklingError, AttributeError, ImportError, IndexError, TypeError,
            ValueError) as error:
        raise InputError(f"{source}: unreadable FrankMocap pickle ({_first_line(error)})") from None
    if not isinstance(data, dict) or not isinstance(data.get("pred_output_list"), (list, tuple)):
        raise InputError(f"{source}: no 'pred_output_list' (not a FrankMocap prediction file)")
    frame = _frame_from_name(path)
    records: list[HandPoseRecord] = []
    found_left = False
    for person in data["pred_output_list"]:
        if not isinstance(person, dict):
            continue
        for hand_key, handedness in (("right_hand", "right"), ("left_hand", "left")):
            hand = person.get(hand_key)
            if not isinstance(hand, dict) or not hand:
                continue
            if handedness == "left" and not mirror_left:
                found_left = True
                continue
            joints, image_space = _frankmocap_joints(hand, source)
            if joint_order == "smplx":
                joints = smplx_to_mediapipe(joints)
            try:
                keypoints = check_keypoints(joints, f"{source} {hand_key}")
            except KeypointError as error:
                raise InputError(str(error)) from None
            if image_space:
                keypoints = _image_joints_to_metres(keypoints, source, palm_length_m)
            if handedness == "left":
                keypoints = mirror(keypoints)
            records.append(HandPoseRecord(keypoints, source, frame, math.nan, object_name,
                                          mirrored=handedness == "left"))
    if not records:
        if found_left:
            raise InputError(f"{source}: only a left hand (pass --mirror-left to mirror it into a right hand)")
        raise InputError(f"{source}: no hand in 'pred_output_list'")
    return records


def _frankmocap_joints(hand: dict, source: str) -> tuple[np.ndarray, bool]:
    """The hand's 21 joints and whether they are image-space (pixels) rather than metric."""
    for key, image_space in (("pred_joints_smpl", False), ("pred_joints_img", True)):
        if key in hand:
            joints = np.asarray(hand[key], dtype=np.float64)
            if joints.size != NUM_KEYPOINTS * 3:
                raise InputError(f"{source}: '{key}' has shape {joints.shape}, expected (21, 3)")
            return joints.reshape(NUM_KEYPOINTS, 3), image_space
    raise InputError(f"{source}: hand has neither 'pred_joints_smpl' nor 'pred_joints_img'")


def _image_joints_to_metres(keypoints: np.ndarray, source: str, palm_length_m: float | None) -> np.ndarray:
    """Image-space joints are metric joints times one scale plus a shift: undo the scale by the palm length."""
    if palm_length_m is None:
        raise InputError(f"{source}: only image-space joints ('pred_joints_img') and no palm length to scale them")
    palm = np.linalg.norm(keypoints[MIDDLE_MCP] - keypoints[WRIST])
    if palm <= 0:
        raise InputError(f"{source}: degenerate 'pred_joints_img' (zero palm length)")
    return (keypoints - keypoints[WRIST]) * (palm_length_m / palm)
