"""``bench/learning_table.py``: one CSV row per run folder, from a trained and evaluated run, a run stopped before
its summary and evaluation, and an evaluation's own folder."""

from __future__ import annotations

import csv
import io
import json
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
EPISODES = "object,episode,success,hand_affordance_distance\n"


def write_evaluation(path: Path, frames: int, noise: str, successes: dict[str, tuple[int, int]],
                     distances: list[tuple[int, float]]) -> None:
    path.mkdir(parents=True)
    episodes = sum(n for _, n in successes.values())
    overall = {"success": 100 * sum(s for s, _ in successes.values()) / episodes, "stability": None,
               "functionality": 0.0, "posture": 40.0, "lift_rate": 50.0}
    (path / "results.json").write_text(json.dumps(
        {"run": {"method": "dexvip", "seed": 1, "frames": frames, "noise": noise}, "overall": overall}))
    rows = [f"{name},{n},,,,,,,{s},0" for name, (s, n) in successes.items()]
    header = "object,episodes,success,stability,functionality,posture,lift_rate,episode_reward,successes,diverged"
    (path / "per_object.csv").write_text("\n".join([header, *rows, "overall,0,,,,,,,0,0"]) + "\n")
    (path / "episodes.csv").write_text(EPISODES + "".join(f"cup,{k},{s},{d}\n" for k, (s, d) in enumerate(distances)))


def write_metrics(path: Path, records: list[dict]) -> None:
    path.mkdir(parents=True, exist_ok=True)
    (path / "metrics.jsonl").write_text("".join(json.dumps(r) + "\n" for r in records))


def table(*args: str) -> list[dict]:
    result = subprocess.run([sys.executable, "bench/learning_table.py", "--header", *args], cwd=REPO,
                            capture_output=True, text=True, timeout=60)
    assert result.returncode == 0, result.stderr
    return list(csv.DictReader(io.StringIO(result.stdout)))


@pytest.mark.slow
def test_a_trained_and_evaluated_run(tmp_path):
    run = tmp_path / "heavy-seed0"
    write_metrics(run, [{"frames": 50_000, "success_rate": 0.1, "lift_rate": 0.0, "success_rate/cup": 0.0},
                        {"frames": 100_000, "success_rate": 0.3, "lift_rate": 0.2, "success_rate/cup": 0.4},
                        {"frames": 200_000, "success_rate": 0.5, "lift_rate": 0.4}])
    (run / "summary.json").write_text(json.dumps({"frames": 200_000, "run": {
        "method": "dexvip", "seed": 0, "code_version": "abc1234",
        "overrides": ["noise=heavy", "seed=0", "resume=auto", "logger.backend=csv", "agent.ppo.lr=1e-4"]}}))
    write_evaluation(run / "eval", 200_000, "heavy", {"cup": (1, 2), "door_knob": (2, 2)},
                     [(1, 0.04), (0, 0.2), (1, 0.06)])
    (run / "eval" / "selection.json").write_text(json.dumps({"candidates": [
        {"frames": 100_000, "success": 50.0}, {"frames": 200_000, "success": 66.66666}]}))
    (row,) = table(str(run))
    assert row["label"] == "heavy-seed0" and row["method"] == "dexvip" and row["seed"] == "0"
    assert row["commit"] == "abc1234" and row["overrides"] == "noise=heavy agent.ppo.lr=1e-4"
    assert (row["frames"], row["eval_frames"], row["eval_noise"]) == ("200000", "200000", "heavy")
    assert row["selection"] == "100000=50.0 200000=66.7"
    assert (row["success"], row["stability"], row["posture"], row["lift"]) == ("75.0", "", "40.0", "50.0")
    assert row["success_by_object"] == "cup=1/2 door_knob=2/2"
    assert row["grasp_affordance_distance_m"] == "0.050"  # the median of the successful episodes' distances
    assert row["train_success_per_100k"] == "0.200 0.500"
    assert row["train_lift_per_100k"] == "0.100 0.400"
    assert row["train_success_per_100k_by_object"] == "cup=0.200 -"  # the second window did not log the object


@pytest.mark.slow
def test_a_run_without_summary_or_evaluation_and_an_evaluation_folder(tmp_path):
    stopped = tmp_path / "stopped"
    write_metrics(stopped, [{"frames": 100_000, "success_rate": 0.25, "lift_rate": 0.0, "noise_scale": 1.0}])
    (stopped / ".hydra").mkdir()
    (stopped / ".hydra" / "overrides.yaml").write_text("- seed=3\n- noise=light\n")
    (stopped / ".hydra" / "config.yaml").write_text("seed: 3\nmethod:\n  name: graff\n")
    checkpoint = tmp_path / "cup_1600000"
    write_evaluation(checkpoint, 1_600_000, "none", {"cup": (19, 20)}, [(1, 0.043)])
    first, second = table(str(stopped), str(checkpoint), "--label", "runs/stopped", "cup_checkpoints/1.6M")
    assert (first["label"], first["method"], first["seed"], first["commit"]) == ("runs/stopped", "graff", "3", "")
    assert (first["overrides"], first["frames"], first["success"]) == ("noise=light", "100000", "")
    assert (first["train_success_per_100k"], first["noise_scale_per_100k"]) == ("0.250", "1.000")
    assert (second["label"], second["seed"], second["frames"], second["train_success_per_100k"]) == (
        "cup_checkpoints/1.6M", "1", "", "")
    assert (second["eval_frames"], second["eval_noise"], second["success"]) == ("1600000", "none", "95.0")
    assert second["success_by_object"] == "cup=19/20"


@pytest.mark.slow
def test_a_folder_that_is_no_run_is_named(tmp_path):
    result = subprocess.run([sys.executable, "bench/learning_table.py", str(tmp_path)], cwd=REPO,
                            capture_output=True, text=True, timeout=60)
    assert result.returncode != 0
    last = result.stderr.strip().splitlines()[-1]
    assert last == f"error: {tmp_path}: no summary.json, metrics.jsonl or results.json"
