"""``bench/learning_windows.py --against``: each run's ratio to the reference run of the same seed, per window, in
the mean over the windows and in evaluation success."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]


def write_run(path: Path, success_per_window: list[float], evaluation: float | None = None) -> Path:
    """Two iterations per 100k-frame window, averaging to the given success."""
    path.mkdir(parents=True)
    rows = [{"frames": 100_000 * k + offset, "success_rate": value + delta}
            for k, value in enumerate(success_per_window) for offset, delta in ((50_000, -0.05), (100_000, 0.05))]
    (path / "metrics.jsonl").write_text("".join(json.dumps(r) + "\n" for r in rows))
    if evaluation is not None:
        (path / "eval").mkdir()
        (path / "eval" / "results.json").write_text(json.dumps({"overall": {"success": evaluation}}))
    return path


@pytest.mark.slow
def test_against_divides_each_run_by_the_reference_run_of_its_seed(tmp_path):
    runs = {
        "none/seed 0": write_run(tmp_path / "a", [0.1, 0.5, 0.4], evaluation=60.0),
        "heavy/seed 0": write_run(tmp_path / "b", [0.0, 0.4, 0.5], evaluation=45.0),
        "heavy/seed 1": write_run(tmp_path / "c", [0.0, 0.2, 0.2]),  # no none/seed 1: left out
    }
    result = subprocess.run(
        [sys.executable, "bench/learning_windows.py", *(f"{label}={path}" for label, path in runs.items()),
         "--metrics", "success_rate", "--against", "none", "--from", "100000"],
        cwd=REPO, capture_output=True, text=True, timeout=60,
    )
    assert result.returncode == 0, result.stderr
    table = result.stdout[result.stdout.index("**success_rate against none**"):].splitlines()
    assert table[2] == "| run | 0.1–0.2M | 0.2–0.3M | mean 0.1–0.3M | evaluation success |"
    rows = [line for line in table if line.startswith("| heavy")]
    assert rows == ["| heavy/seed 0 | 0.400 / 0.500 = 0.8× | 0.500 / 0.400 = 1.25× | 0.450 / 0.450 = 1× "
                    "| 45.0 / 60.0 = 0.75× |"]


@pytest.mark.slow
def test_against_pools_the_seeds_of_a_setting(tmp_path):
    runs = {
        "none/seed 0": write_run(tmp_path / "a", [0.4, 0.6], evaluation=60.0),
        "none/seed 1": write_run(tmp_path / "b", [0.2, 0.2], evaluation=40.0),
        "heavy/seed 0": write_run(tmp_path / "c", [0.2, 0.6], evaluation=30.0),
        "heavy/seed 1": write_run(tmp_path / "d", [0.2, 0.1], evaluation=50.0),
    }
    result = subprocess.run(
        [sys.executable, "bench/learning_windows.py", *(f"{label}={path}" for label, path in runs.items()),
         "--metrics", "success_rate", "--against", "none"],
        cwd=REPO, capture_output=True, text=True, timeout=60,
    )
    assert result.returncode == 0, result.stderr
    table = result.stdout[result.stdout.index("**success_rate against none**"):].splitlines()
    rows = [line for line in table if line.startswith("| heavy")]
    assert len(rows) == 3 and rows[2] == ("| heavy, mean of 2 seeds | 0.200 / 0.300 = 0.667× | 0.350 / 0.400 = 0.875× "
                       "| 0.275 / 0.350 = 0.786× | 40.0 / 50.0 = 0.8× |")


@pytest.mark.slow
def test_a_metric_a_run_did_not_log_leaves_its_cells_empty(tmp_path):
    """A metric of newer code (e.g. ``lr``) beside an older run: blank cells, no warning; small values keep
    their digits."""
    old = write_run(tmp_path / "old", [0.1, 0.2])
    new = write_run(tmp_path / "new", [0.1, 0.2])
    rows = [json.loads(line) for line in (new / "metrics.jsonl").read_text().splitlines()]
    (new / "metrics.jsonl").write_text("".join(json.dumps({**r, "lr": 1e-4 * (1 - r["frames"] / 200_000)}) + "\n"
                                               for r in rows))
    result = subprocess.run(
        [sys.executable, "-W", "error", "bench/learning_windows.py", f"old={old}", f"new={new}", "--metrics", "lr"],
        cwd=REPO, capture_output=True, text=True, timeout=60,
    )
    assert result.returncode == 0, result.stderr
    lines = result.stdout.splitlines()
    assert "| old |  |  |" in lines
    assert "| new | 6.25e-05 | 1.25e-05 |" in lines
