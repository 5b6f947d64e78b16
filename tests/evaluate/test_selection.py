"""Checkpoint selection (``eval.select_from``): kept checkpoints, validation yaws, the choice, and the
after-training evaluation of the chosen checkpoint."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest
import torch

from dexvip.evaluation import selection
from dexvip.evaluation.protocol import episode_schedule
from dexvip.training.checkpoint import keep_snapshot, kept_snapshots, load_checkpoint, save_checkpoint, snapshot_path
from tests.train.test_train import train


def test_kept_snapshots_are_the_newest_copies_of_the_checkpoint(tmp_path):
    last = tmp_path / "last.pt"
    for frames in (100, 200, 300, 400):
        save_checkpoint(last, {"frames": frames})
        keep_snapshot(last, frames, keep=2)
    assert kept_snapshots(tmp_path) == [snapshot_path(tmp_path, 300), snapshot_path(tmp_path, 400)]
    assert load_checkpoint(snapshot_path(tmp_path, 300))["frames"] == 300
    assert sorted(p.name for p in tmp_path.iterdir()) == ["frames_0000000300.pt", "frames_0000000400.pt", "last.pt"]


def test_validation_yaws_lie_between_the_test_yaws():
    test = [s.yaw for s in episode_schedule(["cup"], 5)]
    held_out = [s.yaw for s in episode_schedule(["cup"], 4, held_out=True)]
    assert np.allclose(test, np.linspace(0, np.pi, 5))
    assert np.allclose(held_out, [np.pi / 8, 3 * np.pi / 8, 5 * np.pi / 8, 7 * np.pi / 8])
    assert not set(np.round(test, 6)) & set(np.round(held_out, 6))


@pytest.mark.parametrize("scores, chosen", [([10.0, 30.0, 20.0], 1), ([30.0, 10.0, 30.0], 2), ([0.0, 0.0, 0.0], 2)])
def test_the_choice_is_the_highest_validation_success_and_the_later_on_a_tie(monkeypatch, scores, chosen):
    paths = [Path(f"frames_{k}.pt") for k in range(3)]
    by_path = {p: {"checkpoint": str(p), "frames": 100 * (k + 1), "success": s} for k, (p, s) in enumerate(zip(paths, scores))}
    monkeypatch.setattr(selection, "validation_success", lambda cfg, path: by_path[path])
    best, table = selection.select_checkpoint(None, paths)
    assert best == paths[chosen]
    assert [row["success"] for row in table] == scores


@pytest.mark.slow
def test_training_evaluates_the_selected_checkpoint_and_keeps_the_scores(tmp_path):
    result = train(f"hydra.run.dir={tmp_path}", "collector.total_frames=800", "checkpoints_kept=2",
                   "eval.select_from=2", "eval.selection_episodes_per_object=2")
    assert result.returncode == 0, result.stderr[-2000:]
    checkpoints = tmp_path / "checkpoints"
    assert kept_snapshots(checkpoints) == [snapshot_path(checkpoints, 600), snapshot_path(checkpoints, 800)]
    final = load_checkpoint(checkpoints / "last.pt")
    kept = load_checkpoint(snapshot_path(checkpoints, 800))
    assert kept["frames"] == final["frames"] == 800
    assert all(torch.equal(kept["loss"][k], v) for k, v in final["loss"].items())
    chosen = json.loads((tmp_path / "eval" / "selection.json").read_text())
    assert [c["frames"] for c in chosen["candidates"]] == [600, 800]
    assert all(c["episodes"] == 2 for c in chosen["candidates"])
    best = max(chosen["candidates"], key=lambda c: (c["success"], c["frames"]))
    assert chosen["chosen"] == best["checkpoint"]
    run = json.loads((tmp_path / "eval" / "results.json").read_text())["run"]
    assert (run["checkpoint"], run["frames"]) == (best["checkpoint"], best["frames"])
    assert (run["method"], run["reward"], run["method_reward"]) == ("dexvip", "full", "full")


@pytest.mark.slow
def test_a_finished_evaluated_run_resumed_is_left_as_it_is(tmp_path):
    assert train(f"hydra.run.dir={tmp_path}").returncode == 0
    results = tmp_path / "eval" / "results.json"
    before = (results.stat().st_mtime_ns, (tmp_path / "summary.json").read_text())
    again = train(f"hydra.run.dir={tmp_path}", "resume=true")
    assert again.returncode == 0, again.stderr[-2000:]
    assert "already complete and evaluated" in again.stdout
    assert (results.stat().st_mtime_ns, (tmp_path / "summary.json").read_text()) == before
    # An archived copy (the run without its checkpoints, as bench/sweep_archive.sh keeps it) is skipped on its
    # summary alone.
    shutil.rmtree(tmp_path / "checkpoints")
    restored = train(f"hydra.run.dir={tmp_path}", "resume=auto")
    assert restored.returncode == 0, restored.stderr[-2000:]
    assert "already complete and evaluated" in restored.stdout
    assert (results.stat().st_mtime_ns, (tmp_path / "summary.json").read_text()) == before
    assert not (tmp_path / "checkpoints").exists()
