"""The compact table of training runs a finding under results/ is written from: one row per run folder, with
the commit, the command line over the preset, the frames, the evaluation's overall metrics, each object's
success and the median hand-affordance distance of the successful grasps (m), the checkpoint selection's
validation success, and the training success, lift and per-object success per 100k-frame window.

    python bench/learning_table.py --header RUN_DIR [RUN_DIR ...] [--label NAME ...] > results/<finding>/runs.csv

A run folder is what ``dexvip.train`` writes (``summary.json``, ``metrics.jsonl``, ``.hydra/``, ``eval/``) or an
evaluation's own folder (``results.json``, ``per_object.csv``, ``episodes.csv``: ``dexvip.evaluate out_dir=``);
what a folder lacks (no evaluation, no metrics, a run stopped before its summary) leaves those cells empty.
"""

from __future__ import annotations

import argparse
import csv
import json
import sys
from pathlib import Path

import numpy as np
import yaml

COLUMNS = ("label", "method", "seed", "commit", "overrides", "frames", "success", "stability", "functionality",
           "posture", "lift", "success_by_object", "grasp_affordance_distance_m", "train_success_per_100k",
           "eval_frames", "eval_noise", "selection", "train_lift_per_100k", "train_success_per_100k_by_object",
           "noise_scale_per_100k")
WINDOW = 100_000
DROPPED = ("logger.", "resume=", "seed=")  # no bearing on what the run learns, or a column of its own
RUN_FILES = ("summary.json", "metrics.jsonl", "results.json", "eval/results.json")  # one of them makes a run folder


def windows(records: list[dict], key: str) -> str:
    """Mean of ``key`` per window of frames (start, start + WINDOW], space-separated; ``-`` for a window in which
    the run logged none (a metric of newer code), an empty string where it logged it in none."""
    cells = []
    for k in range(int(records[-1]["frames"] // WINDOW)):
        values = [r[key] for r in records if k * WINDOW < r["frames"] <= (k + 1) * WINDOW and key in r]
        cells.append(f"{np.mean(values):.3f}" if values else "-")
    return "" if set(cells) <= {"-"} else " ".join(cells)


def row(run: Path, label: str) -> dict:
    summary = json.loads((run / "summary.json").read_text()) if (run / "summary.json").is_file() else {}
    header = summary.get("run") or {}
    hydra = run / ".hydra"
    config = yaml.safe_load((hydra / "config.yaml").read_text()) if (hydra / "config.yaml").is_file() else {}
    overrides = header.get("overrides") or (
        yaml.safe_load((hydra / "overrides.yaml").read_text()) if (hydra / "overrides.yaml").is_file() else [])
    records = [json.loads(line) for line in (run / "metrics.jsonl").read_text().splitlines() if line.strip()] if (
        run / "metrics.jsonl").is_file() else []
    evaluation = next((d for d in (run / "eval", run) if (d / "results.json").is_file()), None)
    results = json.loads((evaluation / "results.json").read_text()) if evaluation else {}
    overall, evaluated = results.get("overall") or {}, results.get("run") or {}
    by_object = {r["object"]: r for r in csv.DictReader(open(evaluation / "per_object.csv"))
                 if r["object"] != "overall"} if evaluation else {}
    episodes = list(csv.DictReader(open(evaluation / "episodes.csv"))) if evaluation and (
        evaluation / "episodes.csv").is_file() else []
    distances = [float(e["hand_affordance_distance"]) for e in episodes if e["success"] == "1"]
    selection = json.loads((evaluation / "selection.json").read_text()) if evaluation and (
        evaluation / "selection.json").is_file() else {}
    number = lambda key: "" if overall.get(key) is None else f"{overall[key]:.1f}"  # noqa: E731
    objects = sorted({key.split("/", 1)[1] for r in records for key in r if key.startswith("success_rate/")})
    return {
        "label": label,
        "method": header.get("method") or evaluated.get("method") or (config.get("method") or {}).get("name", ""),
        "seed": header.get("seed", evaluated.get("seed", config.get("seed", ""))),
        "commit": header.get("code_version", ""),
        "overrides": " ".join(o for o in overrides if not o.startswith(DROPPED)),
        "frames": summary.get("frames") or (records[-1]["frames"] if records else ""),
        "eval_frames": evaluated.get("frames", ""), "eval_noise": evaluated.get("noise", ""),
        "selection": " ".join(f"{c['frames']}={c['success']:.1f}" for c in selection.get("candidates", [])),
        "success": number("success"), "stability": number("stability"), "functionality": number("functionality"),
        "posture": number("posture"), "lift": number("lift_rate"),
        "success_by_object": " ".join(f"{name}={float(r['successes']):.0f}/{r['episodes']}"
                                      for name, r in by_object.items()),
        "grasp_affordance_distance_m": f"{np.median(distances):.3f}" if distances else "",
        "train_success_per_100k": windows(records, "success_rate") if records else "",
        "train_lift_per_100k": windows(records, "lift_rate") if records else "",
        "train_success_per_100k_by_object": "; ".join(
            f"{name}={windows(records, f'success_rate/{name}')}" for name in objects),
        "noise_scale_per_100k": windows(records, "noise_scale") if records else "",
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("runs", nargs="*", type=Path)
    parser.add_argument("--label", nargs="*", default=None, help="one label per run (default: the folder's name)")
    parser.add_argument("--header", action="store_true", help="print the header line first")
    args = parser.parse_args()
    labels = args.label or [run.name for run in args.runs]
    if len(labels) != len(args.runs):
        raise SystemExit(f"error: {len(labels)} labels for {len(args.runs)} run folders")
    for run in args.runs:
        if not any((run / name).is_file() for name in RUN_FILES):
            raise SystemExit(f"error: {run}: no summary.json, metrics.jsonl or results.json")
    writer = csv.DictWriter(sys.stdout, COLUMNS, lineterminator="\n")
    if args.header:
        writer.writeheader()
    for run, label in zip(args.runs, labels):
        writer.writerow(row(run, label))


if __name__ == "__main__":
    main()
