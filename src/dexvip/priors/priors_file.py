"""The priors file: per object, the target robot pose and where it came from (JSON, ``"version": 1``).

Layout::

    {"version": 1,
     "joint_names": [30 names, order dexvip.sim.adroit_model.JOINTS],
     "keypoint_names": [21 names, MediaPipe order],
     "build": {...how it was built: method, clustering, records files, synthetic...},
     "objects": {
       "<object>": {
         "target_pose": {"ARTx": 0.0, ..., "THJ0": -0.3},     # radians / metres, all 30 joints
         "human_keypoints": [[x, y, z] x 21],                 # the medoid hand, metres, Adroit palm frame
         "num_poses": 26, "k": 3, "silhouette": 0.55,
         "cluster_sizes": [19, 5, 2], "outliers": 7,
         "medoid_source": {"source": "...", "frame": 0, "confidence": 0.97},
         "sources": [{"source": "...", "frame": 0, "cluster": 0}, ...]}},
     "skipped": {"<object>": "reason"}}

Training reads it through config ``priors.path`` with :func:`load_priors`.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
from collections.abc import Mapping
from pathlib import Path
from types import MappingProxyType

import numpy as np

from dexvip.errors import UserError
from dexvip.priors.io import write_json_atomic
from dexvip.priors.keypoints import KEYPOINT_NAMES, NUM_KEYPOINTS
from dexvip.sim.adroit_model import JOINTS

PRIORS_VERSION = 1


class PriorsFileError(UserError):
    """A priors file that cannot be read, or an object it does not hold; the message is one line."""


class PriorsFileNotFound(PriorsFileError, FileNotFoundError):
    """The priors file does not exist."""


@dataclasses.dataclass(frozen=True)
class ObjectPrior:
    """One object's consensus pose. ``target_pose`` (30,) in JOINTS order; ``human_keypoints`` (21, 3) m."""

    name: str
    target_pose: np.ndarray
    human_keypoints: np.ndarray
    num_poses: int
    k: int
    silhouette: float
    cluster_sizes: tuple[int, ...]
    outliers: int
    medoid_source: Mapping
    sources: tuple[Mapping, ...]

    def to_json(self) -> dict:
        return {
            "target_pose": {name: float(value) for name, value in zip(JOINTS, self.target_pose)},
            "human_keypoints": np.round(self.human_keypoints, 6).tolist(),
            "num_poses": int(self.num_poses),
            "k": int(self.k),
            "silhouette": None if math.isnan(self.silhouette) else round(float(self.silhouette), 6),
            "cluster_sizes": [int(size) for size in self.cluster_sizes],
            "outliers": int(self.outliers),
            "medoid_source": dict(self.medoid_source),
            "sources": [dict(source) for source in self.sources],
        }


@dataclasses.dataclass(frozen=True)
class Priors:
    """All objects' priors as read from (or to be written to) a priors file."""

    objects: Mapping[str, ObjectPrior]
    build: Mapping
    skipped: Mapping[str, str]
    path: str = "<memory>"

    @property
    def object_names(self) -> tuple[str, ...]:
        return tuple(self.objects)

    def target_pose(self, object_name: str) -> np.ndarray:
        """The object's target robot pose (30,) in JOINTS order (a copy)."""
        prior = self.objects.get(object_name)
        if prior is None:
            raise PriorsFileError(f"no hand-pose prior for object '{object_name}' in {self.path} "
                                  f"(it has {len(self.objects)}: {', '.join(sorted(self.objects)) or 'none'})")
        return prior.target_pose.copy()

    def to_json(self) -> dict:
        return {
            "version": PRIORS_VERSION,
            "joint_names": list(JOINTS),
            "keypoint_names": list(KEYPOINT_NAMES),
            "build": dict(self.build),
            "objects": {name: prior.to_json() for name, prior in self.objects.items()},
            "skipped": dict(self.skipped),
        }


def write_priors(priors: Priors, path: str | os.PathLike) -> Path:
    """Write a priors file atomically."""
    return write_json_atomic(path, priors.to_json())


def load_priors(path: str | os.PathLike) -> Priors:
    """Read and check a priors file; one-line :class:`PriorsFileError` naming the file and field at fault."""
    path = Path(path)
    where = str(path)
    if not path.is_file():
        raise PriorsFileNotFound(f"priors file not found: {where}")
    try:
        payload = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as error:
        raise PriorsFileError(f"{where}: not a JSON priors file ({str(error).splitlines()[0]})") from None
    if not isinstance(payload, dict) or "version" not in payload:
        raise PriorsFileError(f"{where}: no 'version' field (not a priors file)")
    if payload["version"] != PRIORS_VERSION:
        raise PriorsFileError(f"{where}: priors file version {payload['version']!r}, this code reads {PRIORS_VERSION}")
    if payload.get("joint_names") != list(JOINTS):
        raise PriorsFileError(f"{where}: 'joint_names' differ from the Adroit's 30 joints")
    objects_json = payload.get("objects")
    if not isinstance(objects_json, dict):
        raise PriorsFileError(f"{where}: 'objects' missing or not an object")
    objects = {}
    for name, entry in objects_json.items():
        objects[name] = _object_prior(name, entry, where)
    return Priors(MappingProxyType(objects), MappingProxyType(dict(payload.get("build", {}))),
                  MappingProxyType(dict(payload.get("skipped", {}))), where)


def _object_prior(name: str, entry: dict, where: str) -> ObjectPrior:
    field = f"{where}: objects.{name}"
    try:
        pose_json = entry["target_pose"]
        missing = [joint for joint in JOINTS if joint not in pose_json]
        if missing:
            raise PriorsFileError(f"{field}.target_pose lacks joints {', '.join(missing)}")
        pose = np.array([float(pose_json[joint]) for joint in JOINTS])
        keypoints = np.array(entry["human_keypoints"], dtype=np.float64)
        silhouette = entry.get("silhouette")
        prior = ObjectPrior(
            name=name,
            target_pose=pose,
            human_keypoints=keypoints,
            num_poses=int(entry["num_poses"]),
            k=int(entry["k"]),
            silhouette=math.nan if silhouette is None else float(silhouette),
            cluster_sizes=tuple(int(size) for size in entry["cluster_sizes"]),
            outliers=int(entry["outliers"]),
            medoid_source=MappingProxyType(dict(entry["medoid_source"])),
            sources=tuple(MappingProxyType(dict(source)) for source in entry["sources"]),
        )
    except PriorsFileError:
        raise
    except (KeyError, TypeError, ValueError) as error:
        raise PriorsFileError(f"{field}: missing or malformed field ({type(error).__name__}: {error})") from None
    if not np.all(np.isfinite(pose)):
        raise PriorsFileError(f"{field}.target_pose has non-finite values")
    if keypoints.shape != (NUM_KEYPOINTS, 3):
        raise PriorsFileError(f"{field}.human_keypoints has shape {keypoints.shape}, expected (21, 3)")
    return prior
