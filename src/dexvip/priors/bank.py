"""The synthetic pose bank: human keypoints for the 27 objects from a parametric human hand.

No grasp images ship with the project, so each object gets ~26 human hand poses generated from

- a human hand measured once from a real right hand (``measure-hand``: median bone lengths and the median palm
  layout of the MediaPipe keypoints in ``keypoints_right.npy``, stored in ``assets/priors/human_hand.json``);
- the grasp type people use for that object (:data:`OBJECT_GRASPS`, after the grasp taxonomies: power wraps
  for handles, spherical for the apple, tripod/pinch for small things, ...), whose joint angles
  (:data:`GRASP_TEMPLATES`) are varied per sample;
- per-sample hand size, a random camera orientation and position, and keypoint noise like an estimator's;
- about 20% outliers: poses with joint angles drawn uniformly over the hand's range, standing in for failed
  pose estimates (Supp. E, "outlier poses").

The bank is a records file like any estimated one (metadata ``"synthetic": true``, grasp types, which samples
are outliers, the generator's parameters), and ``build`` treats it exactly as records from video.

Parametric hand (palm frame of :func:`dexvip.priors.keypoints.palm_frame`: x towards the index, y dorsal, z
along the fingers; angles in degrees in the templates). Fingers: ``splay`` about y (towards the thumb
positive), then ``mcp``, ``pip``, ``dip`` flexion about the finger's x axis towards the palm. Thumb, from its
rest direction in the palm plane (measured): ``opposition`` swings the metacarpal out of the palm (about the
axis in the palm plane across the thumb), ``adduction`` swings it across the palm (about y), then ``mcp`` and
``ip`` flex about the thumb's own y axis, towards the fingers once opposed. The thumb's rest direction
(:data:`THUMB_REST_ANGLE_DEG` in the palm plane) is set, not measured.
"""

from __future__ import annotations

import dataclasses
import json
import os
import zlib
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from dexvip.priors.io import write_json_atomic
from dexvip.priors.keypoints import (
    BONES,
    FINGER_CHAINS,
    KEYPOINT_NAMES,
    NUM_KEYPOINTS,
    WRIST,
    bone_lengths,
    canonicalise,
    check_keypoints,
)
from dexvip.priors.records import HandPoseRecord, InputError, save_records

HUMAN_HAND_VERSION = 1
BANK_VERSION = 1

CONTACTDB_OBJECTS = ("apple", "cell_phone", "cup", "door_knob", "flashlight", "hammer", "knife", "light_bulb",
                     "mouse", "mug", "pan", "scissors", "stapler", "teapot", "toothbrush", "toothpaste")
OTHER_OBJECTS = ("bottle", "bowl", "jug", "kettle", "ladle", "saucepan", "screwdriver", "spatula", "spoon",
                 "wine_glass", "wrench")
OBJECTS = CONTACTDB_OBJECTS + OTHER_OBJECTS

FINGERS = ("index", "middle", "ring", "little")
FINGER_ANGLES = ("splay", "mcp", "pip", "dip")
THUMB_ANGLES = ("opposition", "adduction", "mcp", "ip")

# Joint angles (degrees) per grasp type: per finger (splay, mcp, pip, dip), thumb (opposition, adduction, mcp, ip).
GRASP_TEMPLATES = {
    "small_wrap": {"index": (2, 65, 85, 45), "middle": (0, 70, 90, 45), "ring": (-3, 72, 90, 45),
                   "little": (-6, 75, 88, 40), "thumb": (55, 35, 30, 25)},
    "medium_wrap": {"index": (3, 50, 65, 35), "middle": (0, 52, 68, 35), "ring": (-4, 55, 68, 35),
                    "little": (-8, 58, 66, 32), "thumb": (60, 25, 22, 18)},
    "large_wrap": {"index": (5, 35, 45, 25), "middle": (0, 37, 48, 25), "ring": (-5, 40, 48, 25),
                   "little": (-10, 42, 46, 22), "thumb": (65, 15, 15, 12)},
    "spherical": {"index": (12, 35, 38, 22), "middle": (2, 38, 40, 22), "ring": (-8, 40, 40, 22),
                  "little": (-18, 42, 38, 20), "thumb": (75, 10, 15, 12)},
    "disk": {"index": (15, 22, 30, 15), "middle": (3, 24, 32, 15), "ring": (-10, 26, 32, 15),
             "little": (-22, 28, 30, 14), "thumb": (80, 0, 10, 8)},
    "tripod": {"index": (4, 45, 35, 18), "middle": (-2, 48, 40, 20), "ring": (-6, 65, 75, 40),
               "little": (-10, 68, 75, 38), "thumb": (70, 30, 22, 22)},
    "pinch": {"index": (2, 42, 50, 28), "middle": (0, 62, 80, 42), "ring": (-3, 66, 84, 42),
              "little": (-6, 70, 84, 40), "thumb": (62, 32, 25, 32)},
    "prismatic": {"index": (4, 55, 25, 10), "middle": (0, 57, 25, 10), "ring": (-4, 58, 25, 10),
                  "little": (-8, 60, 25, 10), "thumb": (68, 30, 12, 10)},
    "loose_fist": {"index": (2, 25, 30, 15), "middle": (0, 27, 32, 15), "ring": (-3, 28, 32, 15),
                   "little": (-6, 30, 30, 14), "thumb": (35, 8, 10, 10)},
    "index_pointing": {"index": (0, 15, 10, 5), "middle": (0, 70, 90, 45), "ring": (-3, 72, 90, 45),
                       "little": (-6, 75, 88, 40), "thumb": (50, 35, 30, 25)},
    "scissors": {"index": (4, 40, 70, 30), "middle": (0, 42, 72, 30), "ring": (-3, 62, 80, 40),
                 "little": (-6, 65, 80, 38), "thumb": (40, 20, 40, 30)},
}

OBJECT_GRASPS = {
    "apple": "spherical", "cell_phone": "prismatic", "cup": "medium_wrap", "door_knob": "spherical",
    "flashlight": "medium_wrap", "hammer": "small_wrap", "knife": "index_pointing", "light_bulb": "tripod",
    "mouse": "loose_fist", "mug": "small_wrap", "pan": "small_wrap", "scissors": "scissors",
    "stapler": "prismatic", "teapot": "small_wrap", "toothbrush": "small_wrap", "toothpaste": "medium_wrap",
    "bottle": "large_wrap", "bowl": "disk", "jug": "small_wrap", "kettle": "small_wrap", "ladle": "small_wrap",
    "saucepan": "small_wrap", "screwdriver": "small_wrap", "spatula": "small_wrap", "spoon": "tripod",
    "wine_glass": "pinch", "wrench": "small_wrap",
}

# Ranges (degrees) from which outlier poses are drawn: per finger angle, and per thumb angle.
FINGER_RANGE = {"splay": (-15, 15), "mcp": (-10, 90), "pip": (0, 100), "dip": (0, 80)}
THUMB_RANGE = {"opposition": (0, 90), "adduction": (-10, 50), "mcp": (0, 60), "ip": (0, 80)}

# The thumb metacarpal at rest (all thumb angles 0): in the palm plane, this far from the fingers towards the
# index side (a relaxed, abducted thumb; the recorded hand holds its thumb against the index, so it is set).
THUMB_REST_ANGLE_DEG = 40.0

_PALM_POINTS = ("thumb_cmc", "index_mcp", "middle_mcp", "ring_mcp", "little_mcp")


@dataclasses.dataclass(frozen=True)
class HumanHand:
    """A measured right hand: palm points (metres, palm frame) and the finger bone lengths (metres)."""

    palm_points: dict[str, np.ndarray]
    bone_lengths: dict[str, float]
    source: str
    frames: int

    def to_json(self) -> dict:
        return {
            "version": HUMAN_HAND_VERSION,
            "source": self.source,
            "frames": self.frames,
            "frame": "palm frame: x towards the index, y dorsal (back of the hand), z along the fingers; metres",
            "palm_points_m": {name: np.round(point, 6).tolist() for name, point in self.palm_points.items()},
            "bone_lengths_m": {name: round(float(length), 6) for name, length in self.bone_lengths.items()},
        }

    @classmethod
    def from_json(cls, payload: dict, where: str) -> HumanHand:
        try:
            if payload["version"] != HUMAN_HAND_VERSION:
                raise InputError(f"{where}: human hand file version {payload['version']!r}, expected 1")
            palm = {name: np.array(payload["palm_points_m"][name], dtype=np.float64) for name in _PALM_POINTS}
            lengths = {_bone_name(p, c): float(payload["bone_lengths_m"][_bone_name(p, c)]) for p, c in BONES}
            return cls(palm, lengths, str(payload["source"]), int(payload["frames"]))
        except (KeyError, TypeError, ValueError) as error:
            raise InputError(f"{where}: malformed human hand file ({type(error).__name__}: {error})") from None


def _bone_name(parent: int, child: int) -> str:
    return f"{KEYPOINT_NAMES[parent]}-{KEYPOINT_NAMES[child]}"


def measure_hand(keypoints: np.ndarray, source: str) -> HumanHand:
    """Median palm layout and bone lengths of (N, 21, 3) keypoints of one right hand (any frames)."""
    frames = np.asarray(keypoints, dtype=np.float64)
    if frames.ndim != 3 or frames.shape[1:] != (NUM_KEYPOINTS, 3):
        raise InputError(f"{source}: expected (N, 21, 3) keypoints, got shape {frames.shape}")
    frames = frames[np.all(np.isfinite(frames), axis=(1, 2))]
    if len(frames) == 0:
        raise InputError(f"{source}: no frame with finite keypoints")
    canonical = np.array([canonicalise(frame) for frame in frames])
    median = np.median(canonical, axis=0)
    lengths = np.median(bone_lengths(frames), axis=0)
    palm = {name: median[KEYPOINT_NAMES.index(name)] for name in _PALM_POINTS}
    return HumanHand(palm, {_bone_name(p, c): float(length) for (p, c), length in zip(BONES, lengths)},
                     source, len(frames))


def write_human_hand(hand: HumanHand, path: str | os.PathLike) -> Path:
    return write_json_atomic(path, hand.to_json())


def load_human_hand(path: str | os.PathLike) -> HumanHand:
    path = Path(path)
    if not path.is_file():
        raise InputError(f"{path}: human hand file not found (create it with 'python -m dexvip.priors measure-hand')")
    try:
        payload = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, json.JSONDecodeError) as error:
        raise InputError(f"{path}: unreadable human hand file ({str(error).splitlines()[0]})") from None
    return HumanHand.from_json(payload, str(path))


def _rot(axis: np.ndarray, degrees: float) -> np.ndarray:
    return Rotation.from_rotvec(np.radians(degrees) * axis / np.linalg.norm(axis)).as_matrix()


_X, _Y, _Z = np.eye(3)


def hand_keypoints(hand: HumanHand, angles: dict[str, tuple[float, ...]], scale: float = 1.0) -> np.ndarray:
    """(21, 3) keypoints of the parametric hand in its palm frame for ``angles`` (degrees, template layout)."""
    points = np.zeros((NUM_KEYPOINTS, 3))
    length = {(p, c): hand.bone_lengths[_bone_name(p, c)] for p, c in BONES}
    for finger in FINGERS:
        chain = FINGER_CHAINS[finger]
        splay, *flexions = angles[finger]
        points[chain[0]] = hand.palm_points[f"{finger}_mcp"]
        frame = _rot(_Y, splay)
        total = 0.0
        for (start, end), flexion in zip(zip(chain[:-1], chain[1:]), flexions):
            total += flexion
            direction = frame @ _rot(_X, total) @ _Z
            points[end] = points[start] + length[(start, end)] * direction
    cmc, mcp, ip, tip = FINGER_CHAINS["thumb"]
    opposition, adduction, mcp_flexion, ip_flexion = angles["thumb"]
    rest = _rot(_Y, THUMB_REST_ANGLE_DEG) @ _Z
    across = np.cross(_Y, rest)  # in the palm plane, perpendicular to the thumb
    # Thumb frame at rest: z along the metacarpal, y dorsal; opposition swings it out of the palm (towards -y).
    frame = np.stack([np.cross(_Y, rest), _Y, rest], axis=1)
    frame = _rot(_Y, -adduction) @ _rot(across, opposition) @ frame
    points[cmc] = hand.palm_points["thumb_cmc"]
    points[mcp] = points[cmc] + length[(cmc, mcp)] * frame[:, 2]
    total = 0.0
    for (start, end), flexion in ((( mcp, ip), mcp_flexion), ((ip, tip), ip_flexion)):
        total += flexion
        points[end] = points[start] + length[(start, end)] * (frame @ _rot(_Y, -total) @ _Z)
    points[WRIST] = 0.0
    return points * scale


@dataclasses.dataclass(frozen=True)
class BankOptions:
    """Generator parameters: samples per object, outlier share, angle noise (degrees), hand-size spread
    (relative), keypoint noise (metres), seed."""

    samples_per_object: int
    outlier_fraction: float
    angle_noise_deg: float
    size_spread: float
    keypoint_noise_m: float
    seed: int


def _jittered(template: dict, rng: np.random.Generator, noise_deg: float) -> dict:
    return {part: tuple(np.asarray(values, dtype=np.float64) + rng.normal(0.0, noise_deg, len(values)))
            for part, values in template.items()}


def _random_angles(rng: np.random.Generator) -> dict:
    angles = {finger: tuple(rng.uniform(*FINGER_RANGE[name]) for name in FINGER_ANGLES) for finger in FINGERS}
    angles["thumb"] = tuple(rng.uniform(*THUMB_RANGE[name]) for name in THUMB_ANGLES)
    return angles


def generate_bank(hand: HumanHand, options: BankOptions,
                  objects: tuple[str, ...] = OBJECTS) -> tuple[list[HandPoseRecord], dict]:
    """Records and metadata of the synthetic bank; the same ``options`` give the same bank."""
    records: list[HandPoseRecord] = []
    outliers: dict[str, list[int]] = {}
    for name in objects:
        template = GRASP_TEMPLATES[OBJECT_GRASPS[name]]
        # One generator per object, seeded by (seed, object name): objects do not shift each other's samples.
        rng = np.random.default_rng([options.seed, zlib.crc32(name.encode())])
        count = options.samples_per_object
        n_outliers = int(round(options.outlier_fraction * count))
        outlier_at = set(rng.choice(count, size=n_outliers, replace=False).tolist())
        outliers[name] = sorted(outlier_at)
        for i in range(count):
            angles = _random_angles(rng) if i in outlier_at else _jittered(template, rng, options.angle_noise_deg)
            scale = 1.0 + rng.uniform(-options.size_spread, options.size_spread)
            points = hand_keypoints(hand, angles, scale)
            camera = Rotation.random(random_state=rng).as_matrix()
            points = points @ camera.T + rng.normal(0.0, 0.3, 3)
            points = points + rng.normal(0.0, options.keypoint_noise_m, points.shape)
            check_keypoints(points, f"synthetic {name} {i}")
            records.append(HandPoseRecord(points, f"synthetic:{name}/{i:02d}", i, float("nan"), name))
    metadata = {
        "synthetic": True,
        "bank_version": BANK_VERSION,
        "description": "synthetic human hand poses from a parametric hand (dexvip.priors.bank), not estimated "
                       "from images",
        "human_hand": hand.source,
        "generator": dataclasses.asdict(options),
        "grasp_types": {name: OBJECT_GRASPS[name] for name in objects},
        "outliers": outliers,
    }
    return records, metadata


def write_bank(path: str | os.PathLike, hand: HumanHand, options: BankOptions,
               objects: tuple[str, ...] = OBJECTS) -> Path:
    records, metadata = generate_bank(hand, options, objects)
    return save_records(path, records, metadata)
