"""The evaluation's files in ``<run>/eval/`` (or ``out_dir``): ``results.json`` (per object and overall, with the
protocol and the speed), ``per_object.csv``, ``episodes.csv`` (one row per episode) and ``final_poses.npz`` (the
hand's final joint angles, for the TSNE of the report); for the robustness grid ``robustness.json`` and
``robustness.csv``. JSON holds no NaN: undefined metrics are null (empty cells in the CSV files).
"""

from __future__ import annotations

import csv
import dataclasses
import json
import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from dexvip.evaluation.metrics import METRICS
from dexvip.evaluation.rollout import EpisodeRecord, Evaluation

RESULTS_NAME = "results.json"
EPISODES_NAME = "episodes.csv"
PER_OBJECT_NAME = "per_object.csv"
POSES_NAME = "final_poses.npz"
ROBUSTNESS_NAME = "robustness.json"
# <run>/eval-<set>: an evaluation on another object set (python -m dexvip.evaluate objects=<set>), kept beside the
# run's own <run>/eval.
UNSEEN_DIR_PREFIX = "eval-"


def json_safe(value):
    """JSON-safe: NaN/inf as null, numpy scalars as Python numbers, containers recursively."""
    if isinstance(value, dict):
        return {k: json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_safe(v) for v in value]
    if isinstance(value, (np.floating, float)):
        return float(value) if math.isfinite(value) else None
    if isinstance(value, (np.integer,)):
        return int(value)
    if isinstance(value, np.bool_):
        return bool(value)
    return value


def episode_rows(records: Sequence[EpisodeRecord]) -> list[dict]:
    return [
        {
            "object": r.spec.object_name,
            "episode": r.spec.episode,
            "yaw_deg": round(math.degrees(r.spec.yaw), 4),
            "success": int(r.result.success),
            "stable": "" if r.result.stable is None else int(r.result.stable),
            "functional": "" if r.result.functional is None else int(r.result.functional),
            "posture": "" if r.result.posture is None else round(r.result.posture, 4),
            "posture_error_deg": "" if r.result.posture_error_deg is None else round(r.result.posture_error_deg, 4),
            "hand_affordance_distance": "" if not math.isfinite(r.result.hand_affordance_distance)
            else round(r.result.hand_affordance_distance, 6),
            "lifted": int(r.result.lifted),
            "reward": round(r.result.reward, 6),
            "diverged": int(r.result.diverged),
            "grasped_steps": r.result.grasped_steps,
            "video": r.video or "",
        }
        for r in records
    ]


def _write_csv(path: Path, rows: list[dict]) -> None:
    with path.open("w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)


def summary_rows(per_object: dict, overall: dict) -> list[dict]:
    keys = ("episodes", *METRICS, "lift_rate", "episode_reward", "successes", "diverged")
    rows = [{"object": name, **{k: summary[k] for k in keys}} for name, summary in per_object.items()]
    rows.append({"object": "overall", **{k: overall[k] for k in keys}})
    return [{k: ("" if isinstance(v, float) and not math.isfinite(v) else v) for k, v in row.items()} for row in rows]


def write_evaluation(out_dir: Path, evaluation: Evaluation, run: dict) -> Path:
    """Write results.json, per_object.csv, episodes.csv and final_poses.npz to ``out_dir``."""
    out_dir.mkdir(parents=True, exist_ok=True)
    payload = {
        "run": run,
        "protocol": dataclasses.asdict(evaluation.protocol),
        "episodes": len(evaluation.records),
        "objects": list(evaluation.per_object),
        "overall": evaluation.overall,
        "per_object": evaluation.per_object,
        "seconds": evaluation.seconds,
        "episodes_per_second": evaluation.episodes_per_second,
        "steps_per_second": evaluation.episodes_per_second * evaluation.protocol.total_steps,
        "worlds": evaluation.worlds,
        "workers": evaluation.workers,
    }
    (out_dir / RESULTS_NAME).write_text(json.dumps(json_safe(payload), indent=2))
    _write_csv(out_dir / PER_OBJECT_NAME, summary_rows(evaluation.per_object, evaluation.overall))
    _write_csv(out_dir / EPISODES_NAME, episode_rows(evaluation.records))
    np.savez(
        out_dir / POSES_NAME,
        joint_pos=np.stack([r.joint_pos for r in evaluation.records]),
        object=np.array([r.spec.object_name for r in evaluation.records]),
        success=np.array([r.result.success for r in evaluation.records]),
    )
    return out_dir

def write_robustness(out_dir: Path, grid: dict, run: dict) -> None:
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / ROBUSTNESS_NAME).write_text(json.dumps(json_safe({"run": run, **grid}), indent=2))
    rows = [{"mass": c["mass"], "scale": c["scale"], "episodes": c["overall"]["episodes"],
             **{k: c["overall"][k] for k in METRICS}} for c in grid["cells"]]
    _write_csv(out_dir / "robustness.csv", rows)

