"""Sweeps through Hydra's submitit launcher: a job interrupted as SLURM preempts one is requeued and resumes in
its own folder, ending like an uninterrupted job; a SIGTERM alone checkpoints and training goes on; the SLURM
preset renders its sbatch file; every job gets resume=auto unless the command line sets resume."""

from __future__ import annotations

import importlib.util
import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from omegaconf import OmegaConf

from dexvip.training import collectors
from dexvip.training.cluster import ResumeAutoUnderSubmitit, sets_resume

REPO = Path(__file__).resolve().parents[2]
TIMING = {"wall_seconds", "fps", "collect_fps"}
requires_submitit = pytest.mark.skipif(
    importlib.util.find_spec("hydra_plugins.hydra_submitit_launcher") is None,
    reason='needs the submitit launcher: pip install -e ".[cluster]"',
)
# 10 batches of 200 frames, a checkpoint every 600: a job interrupted after 4 batches has one to resume.
SWEEP = ("-m", "experiment=smoke", "seed=0,1", "collector.total_frames=2000", "checkpoint_interval=600",
         "eval.after_training=false", "hydra/launcher=submitit_local")
BATCHES = 10


def start_sweep(*overrides: str, env: dict | None = None, stdout=subprocess.DEVNULL) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-m", "dexvip.train", *overrides], cwd=REPO, stdout=stdout, stderr=subprocess.PIPE,
        text=True, env={**os.environ, "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl"), **(env or {})},
    )


def lines(path: Path) -> list[str]:
    return path.read_text().splitlines() if path.exists() else []


def records(run_dir: Path) -> list[dict]:
    return [json.loads(line) for line in lines(run_dir / "metrics.jsonl")]


def data_fields(record: dict) -> dict:
    return {k: v for k, v in record.items() if k not in TIMING}


def descendants(pid: int) -> list[int]:
    """The processes below ``pid`` (children first), from /proc."""
    parents = {}
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            # pid (comm) state ppid ...: comm may hold spaces, so split after its closing parenthesis.
            parents[int(stat.parent.name)] = int(stat.read_text().rsplit(")", 1)[1].split()[1])
        except (OSError, ValueError, IndexError):
            continue
    found, frontier = [], [pid]
    while frontier:
        children = [p for p, parent in parents.items() if parent in frontier]
        found += children
        frontier = children
    return found


def job_process(run_dir: Path) -> int:
    """The process running a job of submitit's local executor: the child of its controller, whose pid is the
    job id that Hydra records in the job's .hydra/hydra.yaml."""
    controller = int(OmegaConf.load(run_dir / ".hydra" / "hydra.yaml").hydra.job.id)
    (task,) = [p for p in descendants(controller) if "submitit.core._submit" in Path(f"/proc/{p}/cmdline").read_text()]
    return task


def signal_job(run_dir: Path, *signals: signal.Signals) -> None:
    """Send ``signals`` to a job's every process, as SLURM does (its collector processes too, if any)."""
    task = job_process(run_dir)
    for sig in signals:
        for pid in [task, *descendants(task)]:
            try:
                os.kill(pid, sig)
            except ProcessLookupError:
                pass


def stop_all(*processes: subprocess.Popen) -> None:
    """End the sweeps this test started and the job processes below them, if still running."""
    for process in processes:
        if process.poll() is None:
            for pid in [*reversed(descendants(process.pid)), process.pid]:
                try:
                    os.kill(pid, signal.SIGKILL)
                except ProcessLookupError:
                    pass
            process.wait(timeout=30)


@requires_submitit
@pytest.mark.slow
def test_a_preempted_job_is_requeued_in_its_folder_and_ends_like_an_uninterrupted_one(tmp_path):
    # A microsecond timestamp in the sweep dir: a requeued job that composed its config anew would land elsewhere.
    reference = start_sweep(*SWEEP, f"hydra.sweep.dir={tmp_path / 'reference'}")
    interrupted = start_sweep(*SWEEP, f"hydra.sweep.dir={tmp_path / 'interrupted'}/${{now:%H-%M-%S-%f}}")
    try:
        deadline = time.monotonic() + 150
        signalled: set[str] = set()
        # Job 0: preempted as SLURM does it (SlurmJob._interrupt): SIGTERM, then submitit's USR2, once it has
        # 4 batches (a checkpoint at 600 frames, and batches past it). Job 1: SIGTERM alone after 3 batches.
        plan = {"0": (4, (signal.SIGTERM, signal.SIGUSR2)), "1": (3, (signal.SIGTERM,))}
        while signalled != set(plan) and time.monotonic() < deadline and interrupted.poll() is None:
            for job, (batches, signals) in plan.items():
                runs = list((tmp_path / "interrupted").glob(f"*/{job}"))
                if job not in signalled and runs and len(lines(runs[0] / "metrics.jsonl")) >= batches:
                    assert len(lines(runs[0] / "metrics.jsonl")) < BATCHES, f"job {job} ended before its signal"
                    signal_job(runs[0], *signals)
                    signalled.add(job)
            time.sleep(0.05)
        ended = interrupted.poll() is not None
        assert signalled == set(plan), f"signalled jobs {signalled}" + (f": {interrupted.stderr.read()[-3000:]}" if ended else "")
        for sweep in (reference, interrupted):
            _, stderr = sweep.communicate(timeout=max(deadline - time.monotonic(), 1))
            assert sweep.returncode == 0, stderr[-3000:]
    finally:
        stop_all(reference, interrupted)

    (sweep_dir,) = (tmp_path / "interrupted").iterdir()
    assert sorted(p.name for p in sweep_dir.iterdir() if not p.name.startswith(".")) == ["0", "1", "multirun.yaml"]
    for job in ("0", "1"):
        ran, expected = records(sweep_dir / job), records(tmp_path / "reference" / job)
        assert [r["frames"] for r in ran] == [200 * (k + 1) for k in range(BATCHES)], job  # each batch once
        assert data_fields(ran[-1]) == data_fields(expected[-1]), job
        assert json.loads((sweep_dir / job / "summary.json").read_text())["frames"] == 2000
        assert "resume=auto" in lines(sweep_dir / job / ".hydra" / "overrides.yaml")[-1]

    log0 = (sweep_dir / "0" / "train.log").read_text()
    requeued = re.search(r"submitit requeues this job at (\d+) frames; it continues from the checkpoint at (\d+)", log0)
    resumed = re.search(r"resumed from \S+ at (\d+) frames", log0)
    assert requeued and resumed, log0[-3000:]
    assert 0 < int(resumed[1]) == int(requeued[2]) < int(requeued[1]) < 2000
    job_id = OmegaConf.load(sweep_dir / "0" / ".hydra" / "hydra.yaml").hydra.job.id
    assert "Requeued job" in (sweep_dir / ".submitit" / job_id / f"{job_id}_0_log.out").read_text()
    # USR2 reached every process of the job, multiprocessing's resource tracker too, which kept running.
    errors = (sweep_dir / ".submitit" / job_id / f"{job_id}_0_log.err").read_text()
    assert "Traceback" not in errors and "resource_tracker" not in errors, errors[-3000:]

    log1 = (sweep_dir / "1" / "train.log").read_text()
    assert "SIGTERM in a submitit job: checkpoint written at" in log1 and "resumed from" not in log1, log1[-3000:]


@requires_submitit
@pytest.mark.slow
def test_the_slurm_preset_submits_one_array_job_with_its_settings(tmp_path):
    """With stand-ins for sbatch, srun and sacct: the sbatch file the preset renders, and the jobs' overrides."""
    bin_dir = tmp_path / "bin"
    bin_dir.mkdir()
    scripts = {
        "sbatch": '#!/bin/sh\ncp "$1" "$(dirname "$1")/submitted.sh"\necho "Submitted batch job 4242"\n',
        "srun": "#!/bin/sh\nexit 0\n",
        "sacct": '#!/bin/sh\necho "JobID|State|NodeList"\n',
    }
    for name, text in scripts.items():
        (bin_dir / name).write_text(text)
        (bin_dir / name).chmod(0o755)
    log = tmp_path / "launch.log"
    with log.open("w") as handle:
        sweep = start_sweep(
            "-m", "experiment=smoke", "method=dexvip,graff", "seed=0,1", "collector.workers=4", "hydra/launcher=slurm",
            "hydra.launcher.partition=cpu_long", "hydra.launcher.timeout_min=90", "hydra.launcher.mem_gb=16",
            f"hydra.sweep.dir={tmp_path / 'sweep'}", env={"PATH": f"{bin_dir}:{os.environ['PATH']}"}, stdout=handle,
        )
        try:
            deadline = time.monotonic() + 60
            submitted = tmp_path / "sweep" / ".submitit" / "submitted.sh"
            while not submitted.exists() and time.monotonic() < deadline and sweep.poll() is None:
                time.sleep(0.1)
            assert submitted.exists(), sweep.stderr.read()[-3000:] if sweep.poll() is not None else "no sbatch call"
            time.sleep(0.5)  # the job lines are logged before sbatch; the launcher now waits on sacct forever
        finally:
            stop_all(sweep)
    sbatch = submitted.read_text()
    for line in ("--array=0-3%4", "--partition=cpu_long", "--time=90", "--mem=16GB", "--cpus-per-task=4",
                 "--job-name=dexvip-smoke", "--signal=USR2@120", "--open-mode=append"):
        assert f"#SBATCH {line}\n" in sbatch, line
    jobs = [line.split(" : ", 1)[1] for line in log.read_text().splitlines() if re.search(r"#\d+ : ", line)]
    assert jobs == [f"experiment=smoke method={m} seed={s} collector.workers=4 resume=auto"
                    for m in ("dexvip", "graff") for s in (0, 1)]


@pytest.mark.parametrize(
    ("launcher", "overrides", "added"),
    [
        ("hydra_plugins.hydra_submitit_launcher.submitit_launcher.SlurmLauncher", ["seed=0,1"], True),
        ("hydra_plugins.hydra_submitit_launcher.submitit_launcher.LocalLauncher", ["seed=0,1"], True),
        ("hydra_plugins.hydra_submitit_launcher.submitit_launcher.SlurmLauncher", ["seed=0,1", "resume=false"], False),
        ("hydra_plugins.hydra_submitit_launcher.submitit_launcher.SlurmLauncher", ["+resume=true"], False),
        ("hydra._internal.core_plugins.basic_launcher.BasicLauncher", ["seed=0,1"], False),
    ],
)
def test_submitit_sweeps_get_resume_auto_unless_the_command_line_sets_resume(launcher, overrides, added):
    config = OmegaConf.create({"hydra": {"launcher": {"_target_": launcher}, "overrides": {"task": list(overrides)}}})
    OmegaConf.set_readonly(config.hydra, True)
    ResumeAutoUnderSubmitit().on_multirun_start(config=config, config_name="config")
    assert list(config.hydra.overrides.task) == [*overrides, *(["resume=auto"] if added else [])]
    assert sets_resume(["~resume"]) and sets_resume(["++resume=auto"]) and not sets_resume(["resumed=1"])


@pytest.mark.parametrize("executor", ["local", ""])
def test_collector_processes_of_a_submitit_job_leave_its_signals_to_the_training_process(monkeypatch, executor):
    """SLURM signals every process of a job: a collector process ignores SIGTERM and USR2 there (the training
    process checkpoints, requeues and stops it), and keeps their defaults elsewhere; Ctrl-C always."""
    monkeypatch.setenv("SUBMITIT_EXECUTOR", executor)
    monkeypatch.setattr(collectors, "make_env", lambda *args: "env")
    cfg = OmegaConf.create({"collector": {"physics_threads": 1}})
    watched = (signal.SIGINT, signal.SIGTERM, signal.SIGUSR2)
    saved = {s: signal.getsignal(s) for s in watched}
    try:
        for s in watched:
            signal.signal(s, signal.SIG_DFL)
        assert collectors._collector_process_env(cfg, 1, 0, True, None) == "env"
        after = {s: signal.getsignal(s) for s in watched}
    finally:
        for s, handler in saved.items():
            signal.signal(s, handler)
    ignored = signal.SIG_IGN if executor else signal.SIG_DFL
    assert after == {signal.SIGINT: signal.SIG_IGN, signal.SIGTERM: ignored, signal.SIGUSR2: ignored}
