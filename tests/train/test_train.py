"""``python -m dexvip.train``: end to end, seeds, exact resume, bad overrides."""

from __future__ import annotations

import json
import logging
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest
import torch
from omegaconf import OmegaConf

from dexvip import paths
from dexvip.errors import UserError
from dexvip.training.checkpoint import load_checkpoint
from dexvip.training.loop import Trainer
from dexvip.training.records import MetricsLog, read_metrics
from dexvip.training.run_header import describe_run, log_run_header, override_text, preset_settings
from dexvip.validation import check_training_config
from tests.conftest import compose_config

REPO = Path(__file__).resolve().parents[2]
# Fields that depend on the machine's speed, not on the data.
TIMING = {"wall_seconds", "fps", "collect_fps"}


def _train_command(overrides) -> list[str]:
    return [sys.executable, "-m", "dexvip.train", "experiment=smoke", *overrides]


def _train_env() -> dict[str, str]:
    return {**os.environ, "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl"), "HYDRA_FULL_ERROR": "0"}


def train(*overrides: str, timeout: float = 120) -> subprocess.CompletedProcess:
    return subprocess.run(_train_command(overrides), cwd=REPO, capture_output=True, text=True, timeout=timeout,
                          env=_train_env())


def train_at_once(*runs: list[str], timeout: float = 300) -> list[subprocess.CompletedProcess]:
    """``train`` with each list of overrides, all at the same time (the runs a test compares are independent,
    and a run's results must not depend on what else the machine runs)."""
    processes = [subprocess.Popen(_train_command(overrides), cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                  text=True, env=_train_env()) for overrides in runs]
    try:
        results = []
        for process in processes:
            stdout, stderr = process.communicate(timeout=timeout)
            results.append(subprocess.CompletedProcess(process.args, process.returncode, stdout, stderr))
        return results
    finally:
        for process in processes:
            if process.poll() is None:
                process.kill()
                process.wait()


def records(run_dir: Path) -> list[dict]:
    return [json.loads(line) for line in (run_dir / "metrics.jsonl").read_text().splitlines()]


def data_fields(record: dict) -> dict:
    return {k: v for k, v in record.items() if k not in TIMING}


@pytest.mark.slow
def test_smoke_run_writes_metrics_checkpoint_and_summary(tmp_path):
    result = train(f"hydra.run.dir={tmp_path}")
    assert result.returncode == 0, result.stderr[-2000:]
    rows = records(tmp_path)
    assert [r["frames"] for r in rows] == [200, 400]
    for key in ("fps", "episode_reward", "success_rate", "lift_rate", "loss_objective", "loss_critic",
                "kl_approx", "clip_fraction", "explained_variance", "reward_succ", "reward_aff", "reward_pose"):
        assert key in rows[-1], key
    # One object: its own rates are the overall ones.
    assert rows[-1]["success_rate/mug_standin"] == rows[-1]["success_rate"]
    assert rows[-1]["lift_rate/mug_standin"] == rows[-1]["lift_rate"]
    state = load_checkpoint(tmp_path / "checkpoints" / "last.pt")
    assert state["frames"] == 400 and state["iteration"] == 2
    assert state["config"]["seed"] == 0 and "env_transform" in state and "optimizer" in state
    assert (tmp_path / ".hydra" / "config.yaml").is_file()
    assert "success=" in result.stdout.splitlines()[-1] or "train summary" in result.stdout
    # The start names the method and what the preset sets.
    output = result.stdout + result.stderr
    assert "method=dexvip (DexVIP" in output and "noise=none" in output
    assert "reward: succ 1, aff 1, pose 1, touch 1; touch gate 0.3" in output and "shaping=none" in output
    run = json.loads((tmp_path / "summary.json").read_text())["run"]
    assert run["reward_weights"] == {"succ": 1.0, "aff": 1.0, "pose": 1.0, "touch": 1.0}
    assert (run["objects"], run["action_mode"], run["total_frames"]) == (["mug_standin"], "absolute", 400)
    assert "experiment=smoke sets (conf/experiment/smoke.yaml): objects=smoke obs=state env.episode_steps=50" in output
    # ... and what the command line changes on top of it (hydra.* keys are not the run's settings).
    assert "command line (over the preset): experiment=smoke\n" in output
    assert run["overrides"] == ["experiment=smoke"]


@pytest.mark.slow
def test_a_scheduled_learning_rate_is_what_the_updates_use(tmp_path):
    """agent.ppo.lr_schedule: each iteration's logged lr is the optimiser's for that update, and the run differs
    from the constant rate's only from the second update. linear: lr * (1 - frames before it / total frames);
    adaptive with a KL target below any update's KL: divided by lr_factor after each update, and the rate the
    last update left is in the checkpoint, for the update after a resume."""
    constant, linear, adaptive = tmp_path / "constant", tmp_path / "linear", tmp_path / "adaptive"
    results = train_at_once(
        [f"hydra.run.dir={constant}"], [f"hydra.run.dir={linear}", "agent.ppo.lr_schedule=linear"],
        [f"hydra.run.dir={adaptive}", "agent.ppo.lr_schedule=adaptive", "agent.ppo.lr_kl_target=1e-12", "agent.ppo.lr_factor=4"],
    )
    assert all(result.returncode == 0 for result in results), [result.stderr[-2000:] for result in results]
    lr = compose_config("experiment=smoke").agent.ppo.lr
    assert [r["lr"] for r in records(constant)] == [lr, lr]
    assert [r["lr"] for r in records(linear)] == pytest.approx([lr, lr / 2])
    assert [r["lr"] for r in records(adaptive)] == pytest.approx([lr, lr / 4])
    for run in (linear, adaptive):
        assert data_fields(records(run)[0]) == data_fields(records(constant)[0])
    last_lr = {run: load_checkpoint(run / "checkpoints" / "last.pt")["optimizer"]["param_groups"][0]["lr"] for run in (linear, adaptive)}
    assert last_lr == pytest.approx({linear: lr / 2, adaptive: lr / 16})


@pytest.mark.parametrize("key, value, default, phrase", [
    ("table_while_grasped", "true", "false", "table 1 (while grasped)"),
    ("lift_on_table", "0.5", "1", "lift 20 (x0.5 with the hand on the table from 1000000 frames)")])
@pytest.mark.parametrize("on", [False, True])
def test_the_run_header_says_when_r_table_and_r_lift_are_paid(caplog, key, value, default, phrase, on):
    cfg = compose_config("experiment=quickstart", f"reward.{key}={value if on else default}")
    run = describe_run(cfg, "quickstart")
    with caplog.at_level(logging.INFO, logger="dexvip.train"):
        log_run_header(run)
    assert ("lift 20" in caplog.text) and ("table 1" in caplog.text)
    assert (phrase in caplog.text) is on
    assert "command line (over the preset): nothing" in caplog.text


def test_the_run_header_says_from_which_frame_r_lift_pays_less_on_the_table(caplog):
    cfg = compose_config("experiment=quickstart", "reward.lift_on_table=0", "reward.lift_on_table_from=1200000")
    with caplog.at_level(logging.INFO, logger="dexvip.train"):
        log_run_header(describe_run(cfg, "quickstart"))
    assert "lift 20 (x0 with the hand on the table from 1200000 frames)" in caplog.text
    caplog.clear()
    with caplog.at_level(logging.INFO, logger="dexvip.train"):
        log_run_header(describe_run(compose_config("experiment=quickstart", "reward.lift_on_table_fade=400000"), "quickstart"))
    assert "lift 20 (x0 with the hand on the table from 1000000 frames, reached over 400000 frames)" in caplog.text


@pytest.mark.parametrize("method, shown", [("dexvip", True), ("touch", False)])
@pytest.mark.parametrize("on_table", ["1", "0"])
def test_the_run_header_names_r_aff_s_grasp_bonus_where_the_method_has_r_aff(caplog, method, shown, on_table):
    # The quickstart's shaping=cpu sets the bonus; the method decides whether it has R_aff to add it to.
    cfg = compose_config("experiment=quickstart", f"method={method}", f"reward.lift_on_table={on_table}")
    with caplog.at_level(logging.INFO, logger="dexvip.train"):
        log_run_header(describe_run(cfg, "quickstart"))
    assert ("+20 while grasped within 0.03 m of the region (falloff 0.02 m)" in caplog.text) is shown
    assert ("on the table as R_lift" in caplog.text) is (shown and on_table == "0")


def test_the_run_header_names_the_command_line_overrides(caplog):
    overrides = ["experiment=quickstart", "noise=heavy", "noise.proprio_std=0"]
    run = describe_run(compose_config(*overrides), "quickstart", overrides)
    assert run["overrides"] == overrides
    with caplog.at_level(logging.INFO, logger="dexvip.train"):
        log_run_header(run)
    assert "command line (over the preset): experiment=quickstart noise=heavy noise.proprio_std=0" in caplog.text


@pytest.mark.parametrize("speed, noslip, epochs, advantage", [("plain", 20, 4, "at every epoch"),
                                                             ("fast", 0, 4, "once per batch")])
def test_the_run_header_names_the_speed_shortcuts(caplog, speed, noslip, epochs, advantage):
    cfg = compose_config("experiment=quickstart", f"speed={speed}")
    assert (cfg.env.physics.noslip_iterations, cfg.agent.ppo.epochs) == (noslip, epochs)
    assert cfg.agent.ppo.advantage_per_epoch is (speed == "plain")
    with caplog.at_level(logging.INFO, logger="dexvip.train"):
        log_run_header(describe_run(cfg, "quickstart"))
    assert f"speed={speed}: noslip_iterations={noslip}; PPO {epochs} epochs, advantage {advantage}" in caplog.text


@pytest.mark.parametrize("critic, inputs, max_kl, loss", [("asymmetric", "true_state_shared_encoder", "0.1", "smooth_l1"),
                                                          ("paper", "observed", "None", "l2")])
def test_the_run_header_names_the_critic(caplog, critic, inputs, max_kl, loss):
    with caplog.at_level(logging.INFO, logger="dexvip.train"):
        log_run_header(describe_run(compose_config("experiment=quickstart", f"critic={critic}"), "quickstart"))
    assert f"critic={critic}: critic_inputs={inputs}, max_kl={max_kl}, critic_loss={loss}" in caplog.text


@pytest.mark.parametrize("override, printed", [
    ("agent.ppo.lr_schedule=constant", "learning rate 0.0001, lr_schedule=constant\n"),
    ("agent.ppo.lr_schedule=adaptive", "learning rate 0.0001, lr_schedule=adaptive (divided by 1.5 after an update of "
                                       "mean KL above 0.032, multiplied below 0.008, floor 1e-06)\n"),
    ("object_sampling=uniform", "light_bulb_standin, object_sampling=uniform; action_mode"),
    ("noise=heavy noise.ramp_success_every_object=false noise.ramp_success_deadline=null",
     "noise=heavy (rising from 0 as training success goes from 0.1 to 0.3)\n"),
    ("noise=heavy noise.ramp_success_deadline=null",
     "noise=heavy (rising from 0 as every object's training success goes from 0.1 to 0.3)\n"),
    ("noise=heavy", "noise=heavy (rising from 0 as every object's training success goes from 0.1 to 0.3, and over "
                    "frames 1000000-1200000 at the latest)\n"),
    ("noise=none", "observation normaliser: statistics updated over the first 1000000 frames, then held "
                   "(collector.normalize_observations_until)\n"),
    ("collector.normalize_observations_until=null", "observation normaliser: statistics updated to the end\n"),
    ("object_sampling=balanced", "light_bulb_standin, object_sampling=balanced (each episode's object drawn with "
                                 "weight 1 - its training success (mean of horizon 100 episodes) + 0.5); action_mode")])
def test_the_run_header_names_the_learning_rate_object_sampling_and_noise_schedule(caplog, override, printed):
    with caplog.at_level(logging.INFO, logger="dexvip.train"):
        log_run_header(describe_run(compose_config("experiment=quickstart", *override.split()), "quickstart"))
    assert printed in caplog.text


def test_a_balanced_run_checkpoints_each_objects_success_for_its_resume(tmp_path):
    overrides = ("experiment=smoke", "objects=quick", "object_sampling=balanced", "eval.after_training=false")
    trainer = Trainer(compose_config(*overrides), tmp_path)
    (rates,) = [name for name in trainer.env.transform.state_dict() if name.endswith(".success_rate")]
    trainer.env.transform.state_dict()[rates].copy_(torch.tensor([0.25, 0.5, 0.75], dtype=torch.float64))
    trainer.frames = 200
    trainer.save()
    trainer.close()
    resumed = Trainer(compose_config(*overrides, "resume=true"), tmp_path)
    assert resumed.env.transform.state_dict()[rates].tolist() == [0.25, 0.5, 0.75]
    resumed.close()


@pytest.mark.slow
def test_resumed_run_continues_exactly_like_an_uninterrupted_one(tmp_path):
    whole, part = tmp_path / "whole", tmp_path / "part"
    for result in train_at_once([f"hydra.run.dir={whole}", "collector.total_frames=600", "eval.after_training=false"],
                                [f"hydra.run.dir={part}", "collector.total_frames=400", "eval.after_training=false"]):
        assert result.returncode == 0, result.stderr[-2000:]
    resumed = train(f"hydra.run.dir={part}", "collector.total_frames=600", "eval.after_training=false", "resume=true")
    assert resumed.returncode == 0, resumed.stderr[-2000:]
    uninterrupted, continued = records(whole), records(part)
    assert [r["frames"] for r in continued] == [200, 400, 600]
    assert data_fields(continued[-1]) == data_fields(uninterrupted[-1])


@pytest.mark.slow
def test_two_collector_processes_train_checkpoint_their_statistics_and_resume(tmp_path):
    from dexvip.evaluation.worlds import observation_stats

    workers = ("collector.workers=2", "collector.frames_per_batch=400", "eval.after_training=false")
    first = train(f"hydra.run.dir={tmp_path}", *workers, "collector.total_frames=800")
    assert first.returncode == 0, first.stderr[-2000:]
    rows = records(tmp_path)
    assert [r["frames"] for r in rows] == [400, 800]
    # 2 workers x 2 worlds x 100 steps of 50-step episodes: every episode of the batch is counted.
    assert rows[-1]["episodes"] == 8
    stats = observation_stats(load_checkpoint(tmp_path / "checkpoints" / "last.pt")["env_transform"])
    assert stats is not None and all(torch.isfinite(v).all() for v in stats.values())
    resumed = train(f"hydra.run.dir={tmp_path}", *workers, "collector.total_frames=1200", "resume=true")
    assert resumed.returncode == 0, resumed.stderr[-2000:]
    assert [r["frames"] for r in records(tmp_path)] == [400, 800, 1200]


@pytest.mark.slow
def test_the_noise_ramp_counts_every_collector_process_frames_into_the_checkpoint(tmp_path):
    result = train(f"hydra.run.dir={tmp_path}", "collector.workers=2", "collector.frames_per_batch=400",
                   "collector.total_frames=800", "eval.after_training=false", "collector.normalize_observations=false",
                   "noise=heavy", "noise.ramp_frames=[0,100000]")
    assert result.returncode == 0, result.stderr[-2000:]
    assert "noise=heavy (rising from 0 over frames 0-100000)" in result.stdout + result.stderr
    state = load_checkpoint(tmp_path / "checkpoints" / "last.pt")["env_transform"]
    (steps,) = [value for key, value in state.items() if key.endswith(".steps")]
    # 2 processes x 2 worlds: each step of worker 0's env is 4 training frames.
    assert int(steps) * 4 == 800


@pytest.mark.slow
def test_before_the_success_ramp_opens_a_noisy_run_is_the_noise_free_run(tmp_path):
    gated = ["noise=heavy", "noise.ramp_success=[0.5,1.0]"]
    runs = {"none": ["noise=none"], "gated": gated,
            "shared_true_critic": [*gated, "agent.model.critic_inputs=true_state_shared_encoder"],
            # No noise, no copies: the shared encoder over the observations (the shortcut of the copies above).
            "shared_true_critic_no_noise": ["noise=none", "agent.model.critic_inputs=true_state_shared_encoder"]}
    rows, output = {}, {}
    results = train_at_once(*([f"hydra.run.dir={tmp_path / name}", "collector.workers=2", "collector.frames_per_batch=400",
                                "collector.total_frames=800", "eval.after_training=false", *overrides]
                               for name, overrides in runs.items()))
    for name, result in zip(runs, results):
        assert result.returncode == 0, result.stderr[-2000:]
        rows[name], output[name] = [data_fields(r) for r in records(tmp_path / name)], result.stdout + result.stderr
    assert "noise=heavy (rising from 0 as training success goes from 0.5 to 1)" in output["gated"]
    assert "critic: the actor's encoder over the noise-free joint_pos" in output["shared_true_critic"]
    assert "over the noise-free observations (the noise changes none)" in output["shared_true_critic_no_noise"]
    for name in ("gated", "shared_true_critic"):
        assert [r.pop("noise_scale") for r in rows[name]] == [0.0, 0.0]
    # Bit for bit: the noise transforms drew nothing, so the policy sampled what the noise-free run sampled;
    # and the shared encoder over the noise-free copies, equal to the observations, is the paper's critic.
    assert rows["gated"] == rows["none"]
    assert rows["shared_true_critic"] == rows["none"]
    assert rows["shared_true_critic_no_noise"] == rows["none"]


@pytest.mark.slow
def test_seed_range_makes_one_run_per_seed_with_different_results(tmp_path):
    result = train("seed=0..1", f"hydra.sweep.dir={tmp_path}", "eval.after_training=false", "collector.total_frames=200")
    assert result.returncode == 0, result.stderr[-2000:]
    runs = sorted(p for p in tmp_path.iterdir() if p.is_dir() and (p / "metrics.jsonl").exists())
    assert [p.name for p in runs] == ["0", "1"]
    a, b = (records(p)[-1] for p in runs)
    assert a["episode_reward"] != b["episode_reward"]


@pytest.mark.parametrize("sweep", [["seed=0..1"], ["-m", "seed=range(0,2)"]], ids=["seed=0..1", "range"])
def test_the_seed_range_and_hydras_range_sweep_launch_the_same_jobs(tmp_path, monkeypatch, sweep):
    """``python -m dexvip.train`` through Hydra's launcher, its training task replaced by one that records each
    job's seed, overrides and folder (no training)."""
    from hydra.core.hydra_config import HydraConfig

    import dexvip.train as train_module

    jobs = []

    def record_job(cfg):
        job = HydraConfig.get()
        jobs.append((cfg.seed, job.job.override_dirname, Path(job.runtime.output_dir).relative_to(tmp_path)))

    monkeypatch.setattr(train_module, "run", record_job)
    monkeypatch.setattr(sys, "argv", ["dexvip.train", *sweep, "experiment=smoke", f"hydra.sweep.dir={tmp_path}"])
    root = logging.getLogger()
    handlers, level = list(root.handlers), root.level
    try:
        train_module.main()
    finally:  # Hydra configured logging and kept the last job's config for its own jobs: not the other tests'
        root.handlers[:], root.level = handlers, level
        HydraConfig.instance().cfg = None
    assert jobs == [(0, "experiment=smoke,seed=0", Path("0")), (1, "experiment=smoke,seed=1", Path("1"))]


@pytest.mark.slow
def test_a_resumed_run_after_a_hard_kill_logs_every_batch_once(tmp_path):
    import signal

    # Checkpoints at 600 frames; killed at 1000 (two batches past it), before the next at 1200.
    _interrupt_a_long_run(tmp_path, signal.SIGKILL, batches=5, checkpoint_interval=600)
    checkpoint_frames = load_checkpoint(tmp_path / "checkpoints" / "last.pt")["frames"]
    logged = [r["frames"] for r in read_metrics(tmp_path / "metrics.jsonl")]  # the kill may tear a line
    assert checkpoint_frames < logged[-1], "killed before any batch past the checkpoint: nothing to test"
    total = logged[-1] + 400
    resumed = train(f"hydra.run.dir={tmp_path}", f"collector.total_frames={total}", "eval.after_training=false",
                    "resume=true")
    assert resumed.returncode == 0, resumed.stderr[-2000:]
    assert [r["frames"] for r in records(tmp_path)] == list(range(200, total + 1, 200))


def test_resuming_drops_the_metrics_logged_after_the_checkpoint_and_a_torn_line(tmp_path):
    metrics = MetricsLog(tmp_path, compose_config("experiment=smoke").logger, run_name="run")
    for frames in (200, 400, 600):
        metrics.write({"frames": frames, "success_rate": 0.5})
    with metrics.path.open("a") as handle:
        handle.write('{"frames": 8')  # the line a kill tore
    metrics.drop_after(400)
    assert [r["frames"] for r in records(tmp_path)] == [200, 400]
    assert sorted(p.name for p in tmp_path.iterdir() if p.is_file()) == ["metrics.jsonl"]


@pytest.mark.slow
def test_a_smoke_run_prints_no_warnings(tmp_path):
    result = train(f"hydra.run.dir={tmp_path}")
    assert result.returncode == 0, result.stderr[-2000:]
    assert [line for line in result.stderr.splitlines() if "Warning" in line] == []


@pytest.mark.parametrize("override", ["collector.frames_per_batch=201", "agent.ppo.minibatches=3", "device=cuda"])
def test_a_bad_batch_or_device_setting_is_a_user_error_naming_the_key(tmp_path, override):
    if override == "device=cuda" and torch.cuda.is_available():
        pytest.skip("CUDA is available here")
    with pytest.raises(UserError, match=re.escape(override)):
        Trainer(compose_config("experiment=smoke", override), tmp_path)


@pytest.mark.slow
def test_a_misspelt_override_fails_in_one_line_without_traceback(tmp_path):
    result = train("agent.ppo.lrr=0.1", f"hydra.run.dir={tmp_path}")
    assert result.returncode != 0
    assert "Traceback" not in result.stderr
    assert "agent.ppo.lrr" in result.stderr


@pytest.mark.slow
def test_zero_physics_threads_fails_in_one_line_naming_the_key(tmp_path):
    result = train("collector.physics_threads=0", "collector.workers=1", f"hydra.run.dir={tmp_path}")
    assert result.returncode != 0
    assert "Traceback" not in result.stderr
    assert "collector.physics_threads=0" in result.stderr


@pytest.mark.parametrize(("override", "value"), [("resume=true", True), ("resume=false", False), ("resume=auto", "auto")])
def test_resume_takes_true_false_or_auto_on_the_command_line(override, value):
    cfg = compose_config("experiment=smoke", override)
    assert cfg.resume == value and type(cfg.resume) is type(value)
    check_training_config(cfg)


def test_resume_true_without_a_checkpoint_names_it_and_suggests_auto(tmp_path):
    checkpoint = tmp_path / "checkpoints" / "last.pt"
    with pytest.raises(UserError, match=re.escape(f"no checkpoint to resume at {checkpoint} (resume=auto")):
        Trainer(compose_config("experiment=smoke", "resume=true"), tmp_path)


def test_resume_auto_starts_a_new_run_then_continues_its_checkpoint(tmp_path):
    """The requeued sweep job: a new run while there is no checkpoint, the checkpoint's run once there is one."""
    overrides = ("experiment=smoke", "eval.after_training=false", "collector.normalize_observations=false")
    fresh = Trainer(compose_config(*overrides, "resume=auto"), tmp_path)
    assert fresh.frames == 0
    fresh.frames = 200  # as if it had collected a batch
    fresh.save()
    fresh.close()
    for resume, frames in (("auto", 200), ("true", 200), ("false", 0)):
        trainer = Trainer(compose_config(*overrides, f"resume={resume}"), tmp_path)
        assert trainer.frames == frames, resume
        trainer.close()


@pytest.mark.slow
def test_resume_with_a_torn_checkpoint_names_the_file(tmp_path):
    checkpoint = tmp_path / "checkpoints" / "last.pt"
    checkpoint.parent.mkdir(parents=True)
    checkpoint.write_bytes(b"not a checkpoint")
    result = train(f"hydra.run.dir={tmp_path}", "resume=true")
    assert result.returncode != 0
    assert str(checkpoint) in result.stderr
    assert "Traceback" not in result.stderr


def _interrupt_a_long_run(
    tmp_path, sig, *overrides: str, group: bool = False, batches: int = 1, checkpoint_interval: int = 1_000_000
) -> tuple[int, str]:
    """Start a long smoke run, send ``sig`` (to its whole process group with ``group``, as a terminal's Ctrl-C
    does) once it has logged ``batches`` batches, and return its exit code and stderr."""
    import time

    process = subprocess.Popen(
        [sys.executable, "-m", "dexvip.train", "experiment=smoke", "collector.total_frames=1000000",
         f"checkpoint_interval={checkpoint_interval}", "eval.after_training=false", f"hydra.run.dir={tmp_path}",
         *overrides],
        cwd=REPO, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, start_new_session=group,
        env={**os.environ, "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")},
    )
    metrics = tmp_path / "metrics.jsonl"
    deadline = time.monotonic() + 120
    while not (metrics.exists() and len(metrics.read_text().splitlines()) >= batches) and time.monotonic() < deadline:
        time.sleep(0.05)
    if group:
        os.killpg(process.pid, sig)
    else:
        process.send_signal(sig)
    _, stderr = process.communicate(timeout=60)
    return process.returncode, stderr


@pytest.mark.slow
def test_sigterm_writes_a_checkpoint_and_exits(tmp_path):
    import signal

    returncode, stderr = _interrupt_a_long_run(tmp_path, signal.SIGTERM)
    assert returncode == 128 + signal.SIGTERM and "Traceback" not in stderr, stderr[-2000:]
    state = load_checkpoint(tmp_path / "checkpoints" / "last.pt")
    assert 0 < state["frames"] < 1_000_000
    assert state["frames"] == records(tmp_path)[-1]["frames"]


@pytest.mark.slow
def test_ctrl_c_with_collector_processes_writes_a_checkpoint_and_exits_cleanly(tmp_path):
    import signal

    returncode, stderr = _interrupt_a_long_run(
        tmp_path, signal.SIGINT, "collector.workers=2", "collector.frames_per_batch=400", group=True
    )
    assert returncode == 128 + signal.SIGINT and "Traceback" not in stderr, stderr[-2000:]
    state = load_checkpoint(tmp_path / "checkpoints" / "last.pt")
    assert state["frames"] == records(tmp_path)[-1]["frames"] > 0
    assert "signal 2: checkpoint written" in (tmp_path / "train.log").read_text()


@pytest.mark.slow
def test_a_signal_stops_a_multirun_before_its_next_job(tmp_path):
    import signal
    import time

    sweep = tmp_path / "sweep"
    process = subprocess.Popen(
        [sys.executable, "-m", "dexvip.train", "-m", "experiment=smoke", "seed=0,1", "collector.total_frames=1000000",
         "eval.after_training=false", f"hydra.sweep.dir={sweep}"],
        cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        env={**os.environ, "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")},
    )
    metrics = sweep / "0" / "metrics.jsonl"
    deadline = time.monotonic() + 120
    while not (metrics.exists() and metrics.read_text().strip()) and time.monotonic() < deadline:
        time.sleep(0.05)
    process.send_signal(signal.SIGTERM)
    stdout, stderr = process.communicate(timeout=60)
    assert process.returncode == 128 + signal.SIGTERM and "Traceback" not in stderr, stderr[-2000:]
    assert "interrupted by signal 15" in stdout
    assert load_checkpoint(sweep / "0" / "checkpoints" / "last.pt")["frames"] > 0
    assert not (sweep / "1").exists()


def test_the_preset_settings_printed_at_start_are_the_values_the_run_gets():
    settings = preset_settings("quickstart")
    assert settings[:5] == ["objects=quick", "obs=state", "shaping=cpu", "noise_schedule=success_every_object_deadline",
                            "critic=asymmetric"]
    cfg = compose_config()
    assert (cfg.objects.set, cfg.obs.name, cfg.shaping.name, cfg.noise_schedule.name, cfg.critic.name) == (
        "quick", "state", "cpu", "success_every_object_deadline", "asymmetric")
    for setting in settings[5:]:
        key, value = setting.split("=", 1)
        node = OmegaConf.select(cfg, key)
        node = OmegaConf.to_container(node) if OmegaConf.is_config(node) else node
        assert override_text(node) == value, key
    assert "agent.model.motor_inputs=[joint_pos,joint_vel,hand_aff_dist,touch,ctrl_target,aff_points]" in settings
    assert preset_settings("no_such_preset") == []


def test_a_preset_built_on_another_prints_both_and_its_own_values_win(tmp_path, monkeypatch):
    settings, quick = preset_settings("compare"), preset_settings("quickstart")
    assert settings[:len(quick)] == quick and settings[:3] == ["objects=quick", "obs=state", "shaping=cpu"]
    assert [s.split("=")[0] for s in settings[len(quick):]] == [
        "resume", "eval.after_training_episodes_per_object", "eval.selection_episodes_per_object", "hydra.sweep.dir",
        "hydra.sweep.subdir"]
    cfg = compose_config("experiment=compare")
    for setting in settings[3:]:
        key, value = setting.split("=", 1)
        if key.startswith("hydra."):
            continue
        if key in ("noise_schedule", "critic"):  # a group choice: its option's name
            assert cfg[key].name == value
            continue
        node = OmegaConf.select(cfg, key)
        node = OmegaConf.to_container(node) if OmegaConf.is_config(node) else node
        assert override_text(node) == value, key
    # A preset that changes a value and a group choice of the one it builds on prints only its own.
    (tmp_path / "experiment").mkdir()
    (tmp_path / "experiment" / "quickstart.yaml").write_text((paths.conf_dir() / "experiment" / "quickstart.yaml").read_text())
    (tmp_path / "experiment" / "derived.yaml").write_text(
        "defaults:\n  - quickstart\n  - override /critic: paper\ncheckpoint_interval: 100000\n")
    monkeypatch.setattr(paths, "conf_dir", lambda: tmp_path)
    derived = preset_settings("derived")
    assert "checkpoint_interval=100000" in derived and "checkpoint_interval=200000" not in derived
    assert "critic=paper" in derived and "critic=asymmetric" not in derived


def test_a_resumed_runs_collector_processes_draw_new_episodes_and_a_new_run_keeps_its_seeds():
    from dexvip.training.collectors import collector_env_factories

    cfg = compose_config("experiment=smoke", "collector.workers=3", "collector.worlds_per_worker=4", "seed=7")

    def world_seeds(iteration: int) -> list[int]:
        return [factory.args[2] for factory in collector_env_factories(cfg, iteration)]

    assert world_seeds(0) == [7, 11, 15]
    first_worlds = {s + w for s in world_seeds(0) for w in range(4)}
    resumed = {k: world_seeds(k) for k in (1, 2, 250)}
    for seeds in resumed.values():
        assert [b - a for a, b in zip(seeds, seeds[1:])] == [4, 4]
        assert first_worlds.isdisjoint(s + w for s in seeds for w in range(4))
    assert len({seeds[0] for seeds in resumed.values()}) == 3
