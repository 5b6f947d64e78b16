"""Crash consistency of training: SIGKILL a run at random moments, resume it each time, check what it leaves.

    python bench/fault_injection.py [--kills 10] [--seed 0] [--total-frames 8000] [--checkpoint-interval 1000]
        [--run-dir DIR] [train overrides ...]

A smoke run (``experiment=smoke``, one collector process unless the overrides say otherwise) is started with
``resume=auto`` and killed (its whole process group, collector processes too) ``--kills`` times: at a random
moment one to three batches after it starts logging, or, every third kill, the moment a checkpoint's
temporary file appears (a kill while the checkpoint is being written). After each kill every checkpoint in the run folder must load;
after the last, the run goes on to its total, and then

- ``metrics.jsonl`` holds every batch's frame count once, in order (the resumed run cuts what the killed one
  logged after its checkpoint, and a torn last line);
- the frames redone per kill (logged before the kill, past the checkpoint the run resumed from) are at most
  one checkpoint interval plus one batch.

Last line: ``kills=<n> resumed=<n> torn_checkpoints=<n> duplicate_rows=<n> max_redone_frames=<n>``; the exit
status is 1 if a check failed.
"""

from __future__ import annotations

import argparse
import json
import os
import random
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "src"))

from dexvip.training.checkpoint import CheckpointError, load_checkpoint  # noqa: E402

# After this long without the run finishing or a kill, the benchmark gives up (s).
TIMEOUT = 300.0


def train_command(run_dir: Path, total_frames: int, checkpoint_interval: int, overrides: list[str]) -> list[str]:
    return [sys.executable, "-m", "dexvip.train", "experiment=smoke", f"collector.total_frames={total_frames}",
            f"checkpoint_interval={checkpoint_interval}", "eval.after_training=false", "logger.progress_bar=false",
            "resume=auto", f"hydra.run.dir={run_dir}", *overrides]


def logged_frames(run_dir: Path) -> list[int]:
    """The frame counts of ``metrics.jsonl``'s whole lines (a kill may tear the last one)."""
    path = run_dir / "metrics.jsonl"
    if not path.is_file():
        return []
    frames = []
    for line in path.read_text().splitlines():
        try:
            frames.append(int(json.loads(line)["frames"]))
        except (json.JSONDecodeError, KeyError):
            continue
    return frames


def checkpoint_frames(run_dir: Path) -> int:
    path = run_dir / "checkpoints" / "last.pt"
    return int(load_checkpoint(path)["frames"]) if path.is_file() else 0


def torn_checkpoints(run_dir: Path) -> int:
    """Checkpoints in the run folder that do not load (temporary files of an interrupted write are not ones)."""
    torn = 0
    for path in sorted((run_dir / "checkpoints").glob("*.pt")):
        try:
            load_checkpoint(path)
        except CheckpointError:
            torn += 1
    return torn


def wait_and_kill(process: subprocess.Popen, run_dir: Path, during_write: bool, rng: random.Random) -> bool:
    """Kill ``process``'s group at a random moment one to three batches after it starts logging (or as a
    checkpoint is being written); False if it finished first."""
    rows = len(logged_frames(run_dir)) + 1 + rng.randrange(3)
    deadline = time.monotonic() + TIMEOUT
    while len(logged_frames(run_dir)) < rows:
        if process.poll() is not None:
            return False
        if time.monotonic() > deadline:
            raise TimeoutError("the run logged no batch")
        time.sleep(0.01)
    if during_write:
        checkpoints = run_dir / "checkpoints"
        while not any(checkpoints.glob("*.tmp")):
            if process.poll() is not None:
                return False
            if time.monotonic() > deadline:
                raise TimeoutError("no checkpoint was written")
            time.sleep(0.0005)
    else:
        time.sleep(rng.uniform(0.0, 0.3))  # within the next batch: during its collection or its update
    if process.poll() is not None:
        return False
    os.killpg(process.pid, signal.SIGKILL)
    process.wait()
    return True


def inject_faults(run_dir: Path, kills: int, seed: int, total_frames: int, checkpoint_interval: int,
                  overrides: list[str]) -> dict:
    rng = random.Random(seed)
    command = train_command(run_dir, total_frames, checkpoint_interval, overrides)
    env = {**os.environ, "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}
    done = {"kills": 0, "resumed": 0, "torn_checkpoints": 0, "duplicate_rows": 0, "max_redone_frames": 0}
    logged_at_kill = None
    while True:
        if logged_at_kill is not None:
            done["resumed"] += 1
        resumed_from = checkpoint_frames(run_dir)
        if logged_at_kill is not None:
            done["max_redone_frames"] = max(done["max_redone_frames"], logged_at_kill - resumed_from)
        process = subprocess.Popen(command, cwd=REPO, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                                   text=True, start_new_session=True)
        if done["kills"] < kills and wait_and_kill(process, run_dir, done["kills"] % 3 == 2, rng):
            done["kills"] += 1
            frames = logged_frames(run_dir)
            logged_at_kill = frames[-1] if frames else 0
            done["torn_checkpoints"] += torn_checkpoints(run_dir)
            continue
        _, stderr = process.communicate(timeout=TIMEOUT)
        if process.returncode != 0:
            raise RuntimeError(f"the resumed run failed ({process.returncode}): {stderr.strip()[-500:]}")
        break
    frames = logged_frames(run_dir)
    done["duplicate_rows"] = len(frames) - len(set(frames))
    done["in_order"] = frames == sorted(set(frames))
    done["reached_total"] = bool(frames) and frames[-1] == total_frames == checkpoint_frames(run_dir)
    done["torn_checkpoints"] += torn_checkpoints(run_dir)
    return done


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--kills", type=int, default=10)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--total-frames", type=int, default=8000)
    parser.add_argument("--checkpoint-interval", type=int, default=1000)
    parser.add_argument("--run-dir", type=Path, default=None, help="default: a new temporary folder")
    args, overrides = parser.parse_known_args()
    run_dir = args.run_dir or Path(tempfile.mkdtemp(prefix="fault_injection_"))
    result = inject_faults(run_dir, args.kills, args.seed, args.total_frames, args.checkpoint_interval, overrides)
    batch = load_checkpoint(run_dir / "checkpoints" / "last.pt")["config"]["collector"]["frames_per_batch"]
    ok = (result["torn_checkpoints"] == 0 and result["duplicate_rows"] == 0 and result["in_order"]
          and result["reached_total"] and result["max_redone_frames"] <= args.checkpoint_interval + batch)
    print(f"run dir: {run_dir}; metrics in order: {result['in_order']}; reached the total: {result['reached_total']}")
    print(" ".join(f"{key}={result[key]}" for key in
                   ("kills", "resumed", "torn_checkpoints", "duplicate_rows", "max_redone_frames")))
    sys.exit(0 if ok else 1)


if __name__ == "__main__":
    main()
