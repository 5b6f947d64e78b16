"""The report's compact tables: what the report reads of every run, in four files beside it, so that
``python -m dexvip.report tables=<dir>`` writes the same report again without the run folders (which stay out
of git: their checkpoints and logs are hundreds of MB a sweep).

- ``runs.json``: each run's identity (method, rewards, noise and its schedule, seed, code version, training
  command) and its evaluations' ``results.json`` (on its own objects and on each object set it never trained
  on) and ``robustness.json``;
- ``episodes.csv``: every evaluation episode, with the run and the object set (empty: the run's own objects);
- ``training.csv``: the training curve of each run (frames, success and lift rate of every iteration);
- ``final_poses.npz``: each evaluation's final hand poses (for the TSNE), keyed ``<run index>.<array>``.
"""

from __future__ import annotations

import csv
import dataclasses
import json
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from dexvip.reporting.runs import ReportError, RunData

RUNS_FILE, EPISODES_FILE, TRAINING_FILE, POSES_FILE = "runs.json", "episodes.csv", "training.csv", "final_poses.npz"
COMPACT_FILES = (RUNS_FILE, EPISODES_FILE, TRAINING_FILE, POSES_FILE)
TRAINING_KEYS = ("frames", "success_rate", "lift_rate")
IDENTITY = ("method", "reward", "method_reward", "noise", "noise_schedule", "seed", "code_version", "overrides",
            "priors_path")


def run_names(runs: Sequence[RunData]) -> list[str]:
    """Each run's folder name, with its parent's where two runs share one."""
    names = [r.path.name for r in runs]
    return [f"{r.path.parent.name}/{r.path.name}" if names.count(r.path.name) > 1 else r.path.name for r in runs]


def write_compact(out: Path, runs: Sequence[RunData]) -> None:
    """Write the four compact tables of ``runs`` into ``out``."""
    names = run_names(runs)
    entries, episodes, training, poses = [], [], [], {}
    for index, (name, run) in enumerate(zip(names, runs)):
        entries.append({"name": name, **{key: getattr(run, key) for key in IDENTITY}, "results": run.results,
                        "robustness": run.robustness,
                        "unseen": {held_out: other.results for held_out, other in run.unseen.items()}})
        for held_out, evaluation in [("", run), *run.unseen.items()]:
            episodes += [{"run": name, "objects": held_out, **row} for row in evaluation.episodes or []]
        training += [{"run": name, **{key: record.get(key) for key in TRAINING_KEYS}} for record in run.metrics]
        poses.update({f"{index}.{key}": value for key, value in (run.poses or {}).items()})
    (out / RUNS_FILE).write_text(json.dumps(entries, indent=1) + "\n")
    _write_rows(out / EPISODES_FILE, episodes)
    _write_rows(out / TRAINING_FILE, training)
    np.savez_compressed(out / POSES_FILE, **poses)


def _write_rows(path: Path, rows: list[dict]) -> None:
    columns = list(dict.fromkeys(key for row in rows for key in row)) or ["run"]
    with path.open("w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=columns)
        writer.writeheader()
        writer.writerows(rows)


def _read_rows(path: Path) -> list[dict]:
    with path.open(newline="") as handle:
        return list(csv.DictReader(handle))


def _number(text: str) -> float | int | None:
    if text in ("", "None"):
        return None
    value = float(text)
    return int(value) if value.is_integer() and "." not in text else value


def read_compact(folder: str | Path) -> list[RunData]:
    """The runs of the compact tables in ``folder``, as :func:`~dexvip.reporting.runs.load_run` reads a run dir."""
    folder = Path(folder)
    missing = [name for name in COMPACT_FILES if not (folder / name).is_file()]
    if missing:
        raise ReportError(f"{folder}: not the report's compact tables (no {', '.join(missing)})")
    try:
        entries = json.loads((folder / RUNS_FILE).read_text())
        episodes, training = _read_rows(folder / EPISODES_FILE), _read_rows(folder / TRAINING_FILE)
        with np.load(folder / POSES_FILE, allow_pickle=False) as data:
            arrays = {key: data[key] for key in data.files}
    except (OSError, ValueError, json.JSONDecodeError) as error:
        raise ReportError(f"{folder}: a compact table is not readable ({error})") from None
    runs = []
    for index, entry in enumerate(entries):
        name = entry["name"]

        def rows_of(held_out: str, name: str = name) -> list[dict] | None:
            found = [{k: v for k, v in row.items() if k not in ("run", "objects")} for row in episodes
                     if row["run"] == name and row["objects"] == held_out]
            return found or None

        metrics = [{key: _number(row[key]) for key in TRAINING_KEYS} for row in training if row["run"] == name]
        poses = {key.split(".", 1)[1]: value for key, value in arrays.items() if key.split(".", 1)[0] == str(index)}
        run = RunData(path=Path(name), **{key: entry[key] for key in IDENTITY}, metrics=metrics,
                      results=entry["results"], episodes=rows_of(""), robustness=entry["robustness"],
                      poses=poses or None)
        run.unseen = {held_out: dataclasses.replace(run, results=results, episodes=rows_of(held_out), robustness=None,
                                                    poses=None, unseen={})
                      for held_out, results in entry["unseen"].items()}
        runs.append(run)
    return runs
