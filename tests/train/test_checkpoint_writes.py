"""A checkpoint that cannot be written (full disk, unwritable folder) keeps the previous one and stops the run
with one line."""

from __future__ import annotations

import errno

import pytest
import torch

from dexvip.training.checkpoint import CheckpointError, keep_snapshot, kept_snapshots, load_checkpoint, save_checkpoint
from tests.train.test_train import train


def test_a_full_disk_mid_write_keeps_the_previous_checkpoint(tmp_path, monkeypatch):
    path = tmp_path / "checkpoints" / "last.pt"
    save_checkpoint(path, {"frames": 200})

    def fill_the_disk(obj, file):
        with open(file, "wb") as handle:
            handle.write(b"half a checkpoint")
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(torch, "save", fill_the_disk)
    with pytest.raises(CheckpointError, match=f"cannot write checkpoint {path}: No space left on device"):
        save_checkpoint(path, {"frames": 400})
    monkeypatch.undo()
    assert load_checkpoint(path)["frames"] == 200
    assert [p.name for p in path.parent.iterdir()] == ["last.pt"]


def test_a_snapshot_that_cannot_be_copied_is_a_checkpoint_error(tmp_path, monkeypatch):
    path = tmp_path / "last.pt"
    save_checkpoint(path, {"frames": 200})
    keep_snapshot(path, 200, keep=2)

    def no_space(source, target):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr("shutil.copyfile", no_space)
    with pytest.raises(CheckpointError, match="No space left on device"):
        keep_snapshot(path, 400, keep=2)
    assert [p.name for p in kept_snapshots(tmp_path)] == ["frames_0000000200.pt"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["frames_0000000200.pt", "last.pt"]


@pytest.mark.slow
def test_a_run_whose_checkpoint_folder_cannot_be_made_stops_in_one_line(tmp_path):
    (tmp_path / "checkpoints").write_text("a file where the folder should be")
    result = train(f"hydra.run.dir={tmp_path}")
    assert result.returncode != 0
    assert "Traceback" not in result.stderr
    lines = [line for line in result.stderr.splitlines() if line.startswith("error:")]
    assert lines == [f"error: cannot write checkpoint {tmp_path / 'checkpoints' / 'last.pt'}: File exists "
                     f"({tmp_path / 'checkpoints'})"], result.stderr[-1500:]
