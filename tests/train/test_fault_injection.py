"""``bench/fault_injection.py`` in its short form: a run killed three times with SIGKILL (once as a checkpoint is
written) and resumed each time reaches its total with whole checkpoints and each batch logged once."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]


@pytest.mark.slow
def test_three_hard_kills_leave_a_consistent_run(tmp_path):
    env = {**os.environ, "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}
    result = subprocess.run(
        [sys.executable, "bench/fault_injection.py", "--kills", "3", "--total-frames", "2400",
         "--checkpoint-interval", "600", "--run-dir", str(tmp_path / "run")],
        cwd=REPO, capture_output=True, text=True, timeout=600, env=env,
    )
    assert result.returncode == 0, result.stdout[-2000:] + result.stderr[-2000:]
    fields = dict(item.split("=") for item in result.stdout.strip().splitlines()[-1].split())
    assert fields["kills"] == fields["resumed"] == "3"
    assert fields["torn_checkpoints"] == fields["duplicate_rows"] == "0"
    assert 0 <= int(fields["max_redone_frames"]) <= 600 + 200
