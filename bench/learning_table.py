"""The compact table of training runs that results/learning/README.md is written from: one row per run folder
(its ``summary.json`` and ``eval/per_object.csv``), with the commit, the command line over the preset, the
frames, the evaluation's overall metrics, each object's success and the median hand-affordance distance of
the successful grasps (from ``eval/episodes.csv``), and the training success per 100k-frame window.

    python bench/learning_table.py RUN_DIR [RUN_DIR ...] [--label NAME ...] >> results/learning/runs.csv
    python bench/learning_table.py --header
"""

from __future__ import annotations

import argparse
import csv
import json
import sys
from pathlib import Path

import numpy as np

COLUMNS = ("label", "method", "seed", "commit", "overrides", "frames", "success", "stability", "functionality",
           "posture", "lift", "success_by_object", "grasp_affordance_distance_m", "train_success_per_100k")


def row(run: Path, label: str) -> dict:
    summary = json.loads((run / "summary.json").read_text())
    header, evaluation = summary["run"], summary.get("evaluation") or {}
    by_object = {r["object"]: r for r in csv.DictReader(open(run / "eval" / "per_object.csv")) if r["object"] != "overall"}
    episodes = list(csv.DictReader(open(run / "eval" / "episodes.csv")))
    distances = [float(e["hand_affordance_distance"]) for e in episodes if e["success"] == "1"]
    records = [json.loads(line) for line in (run / "metrics.jsonl").read_text().splitlines()] if (
        run / "metrics.jsonl").is_file() else []
    windows = []
    if records:
        for k in range(int(records[-1]["frames"] // 100_000)):
            rates = [r["success_rate"] for r in records if k * 100_000 < r["frames"] <= (k + 1) * 100_000]
            windows.append(f"{np.mean(rates):.2f}")
    number = lambda key: "" if evaluation.get(key) is None else f"{evaluation[key]:.1f}"  # noqa: E731
    return {
        "label": label, "method": header["method"], "seed": header["seed"], "commit": header["code_version"],
        "overrides": " ".join(o for o in header["overrides"] if not o.startswith(("logger.", "resume=", "seed="))),
        "frames": summary["frames"], "success": number("success"), "stability": number("stability"),
        "functionality": number("functionality"), "posture": number("posture"), "lift": number("lift_rate"),
        "success_by_object": " ".join(f"{name}={float(r['successes']):.0f}/{r['episodes']}" for name, r in by_object.items()),
        "grasp_affordance_distance_m": f"{np.median(distances):.3f}" if distances else "",
        "train_success_per_100k": " ".join(windows),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("runs", nargs="*", type=Path)
    parser.add_argument("--label", nargs="*", default=None, help="one label per run (default: the folder's name)")
    parser.add_argument("--header", action="store_true", help="print the header line first")
    args = parser.parse_args()
    labels = args.label or [run.name for run in args.runs]
    writer = csv.DictWriter(sys.stdout, COLUMNS, lineterminator="\n")
    if args.header:
        writer.writeheader()
    for run, label in zip(args.runs, labels, strict=True):
        writer.writerow(row(run, label))


if __name__ == "__main__":
    main()
