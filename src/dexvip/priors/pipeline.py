"""``build``: records → retargeting → per-object consensus → priors file (and the retargeted poses for plots).

Records of one source (a video) are retargeted in frame order, each optimisation warm-started from the
previous frame of that source; records from single images or independent samples start from the analytic
solution. An object with fewer than 3 usable poses, a record without an object name, or a degenerate hand is
skipped with one message; the rest carries on.
"""

from __future__ import annotations

import dataclasses
import math
import os
import zipfile
from pathlib import Path

import numpy as np

from dexvip.priors.consensus import MIN_POSES, TooFewPoses, find_consensus
from dexvip.priors.io import Summary, write_with_buffer
from dexvip.priors.keypoints import KeypointError
from dexvip.priors.kinematics import AdroitHand
from dexvip.priors.priors_file import ObjectPrior, Priors
from dexvip.priors.records import HandPoseRecord, InputError, RecordSet
from dexvip.priors.retarget import OptimisationRetargeter, make_retargeter
from dexvip.sim.adroit_model import JOINTS


@dataclasses.dataclass(frozen=True)
class BuildOptions:
    """Retargeting method ("analytic" | "optimisation"), the paper's LFJ4 share, clustering k (None: by
    silhouette up to k_max) and the clustering seed."""

    method: str
    little_metacarpal_ratio: float
    k: int | None
    k_max: int
    seed: int


@dataclasses.dataclass(frozen=True)
class RetargetedPoses:
    """Every retargeted pose of a build: ``keypoints`` (N, 21, 3) in the Adroit palm frame, ``joints`` (N, 30),
    ``cluster`` (N,) (-1 for objects that were skipped), ``medoid`` (N,) bool, ``objects`` (N,) str."""

    objects: np.ndarray
    keypoints: np.ndarray
    joints: np.ndarray
    cluster: np.ndarray
    medoid: np.ndarray

    def save(self, path: str | os.PathLike) -> Path:
        arrays = dataclasses.asdict(self)
        return write_with_buffer(path, lambda buffer: np.savez_compressed(buffer, **arrays))

    @classmethod
    def load(cls, path: str | os.PathLike) -> RetargetedPoses:
        path = Path(path)
        if not path.is_file():
            raise InputError(f"{path}: poses file not found")
        try:
            with np.load(path, allow_pickle=False) as data:
                return cls(**{field.name: data[field.name] for field in dataclasses.fields(cls)})
        except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile) as error:
            raise InputError(f"{path}: not a poses file written by 'build' ({type(error).__name__})") from None


def retarget_records(records: list[HandPoseRecord], retargeter, hand: AdroitHand,
                     summary: Summary) -> list[tuple[HandPoseRecord, np.ndarray]]:
    """(record, joints (30,)) for each usable record, in input order."""
    order = sorted(range(len(records)), key=lambda i: (records[i].source, records[i].frame))
    solved: dict[int, np.ndarray] = {}
    previous_source, previous = None, None
    for i in order:
        record = records[i]
        warm = previous if (record.source == previous_source and previous is not None) else None
        try:
            if isinstance(retargeter, OptimisationRetargeter):
                joints = retargeter.retarget(record.keypoints, warm)
            else:
                joints = retargeter.retarget(record.keypoints)
        except KeypointError as error:
            summary.skip(f"{record.source} frame {record.frame}", str(error))
            previous_source, previous = record.source, None
            continue
        solved[i] = joints
        previous_source, previous = record.source, joints
        summary.ok()
    return [(records[i], solved[i]) for i in range(len(records)) if i in solved]


def build_priors(record_sets: list[tuple[str, RecordSet]], options: BuildOptions,
                 summary: Summary) -> tuple[Priors, RetargetedPoses]:
    """Priors for every object in the records (see module docstring)."""
    hand = AdroitHand()
    retargeter = make_retargeter(options.method, hand, options.little_metacarpal_ratio)
    grouped: dict[str, list[HandPoseRecord]] = {}
    for _, record_set in record_sets:
        for record in record_set.records:
            if not record.object_name:
                summary.skip(f"{record.source} frame {record.frame}", "no object name")
                continue
            grouped.setdefault(record.object_name, []).append(record)

    objects: dict[str, ObjectPrior] = {}
    skipped: dict[str, str] = {}
    pose_rows = []
    for name, records in grouped.items():
        solved = retarget_records(records, retargeter, hand, summary)
        joints = np.array([j for _, j in solved]).reshape(-1, len(JOINTS))
        palm_keypoints = [hand.to_palm_frame(r.keypoints) for r, _ in solved]
        try:
            consensus = find_consensus(joints, options.k, options.k_max, options.seed)
        except TooFewPoses as error:
            skipped[name] = str(error)
            summary.skip(f"object {name}", str(error))
            pose_rows.extend((name, k, j, -1, False) for k, j in zip(palm_keypoints, joints))
            continue
        medoid_record = solved[consensus.medoid][0]
        objects[name] = ObjectPrior(
            name=name,
            target_pose=joints[consensus.medoid],
            human_keypoints=palm_keypoints[consensus.medoid],
            num_poses=len(solved),
            k=consensus.k,
            silhouette=consensus.silhouette,
            cluster_sizes=consensus.cluster_sizes,
            outliers=len(consensus.outliers),
            medoid_source=_source(medoid_record),
            sources=tuple({**_source(r), "cluster": int(c)} for (r, _), c in zip(solved, consensus.labels)),
        )
        pose_rows.extend((name, k, j, int(c), i == consensus.medoid)
                         for i, (k, j, c) in enumerate(zip(palm_keypoints, joints, consensus.labels)))
    synthetic = any(record_set.metadata.get("synthetic", False) for _, record_set in record_sets)
    build = {
        "retarget_method": options.method,
        "little_metacarpal_ratio": options.little_metacarpal_ratio,
        "clustering": {"algorithm": "kmedoids.fasterpam", "init": "build",
                       "dissimilarity": "mean absolute hand-joint angle difference (rad), arm excluded",
                       "k": options.k if options.k is not None else "silhouette", "k_max": options.k_max,
                       "seed": options.seed, "min_poses": MIN_POSES},
        "records": [Path(path).name for path, _ in record_sets],
        "synthetic": synthetic,
        "arm": "slides 0; rotations = palm orientation in the input frame (clipped), ignored by R_pose",
        "wrist": "0 (not observable from a hand without forearm)",
    }
    poses = RetargetedPoses(
        objects=np.array([row[0] for row in pose_rows], dtype=str),
        keypoints=np.array([row[1] for row in pose_rows], dtype=np.float32).reshape(-1, 21, 3),
        joints=np.array([row[2] for row in pose_rows], dtype=np.float32).reshape(-1, len(JOINTS)),
        cluster=np.array([row[3] for row in pose_rows], dtype=np.int64),
        medoid=np.array([row[4] for row in pose_rows], dtype=bool),
    )
    return Priors(objects, build, skipped), poses


def _source(record: HandPoseRecord) -> dict:
    confidence = None if math.isnan(record.confidence) else round(float(record.confidence), 4)
    return {"source": record.source, "frame": int(record.frame), "confidence": confidence}
