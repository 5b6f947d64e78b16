"""Every method composes and trains a few hundred frames; DAPG imitates its demonstrations."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch

from dexvip.sim.objects import load_object
from dexvip.training.demos import DemoError, load_demos, most_similar, read_demo_file, record
from dexvip.training.loop import Trainer
from tests.conftest import compose_config

REPO = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def demo_file(tmp_path_factory) -> Path:
    from hydra import compose, initialize_config_dir

    from dexvip import paths
    from dexvip.evaluation.oracle_lift import register_configs

    register_configs()
    with initialize_config_dir(config_dir=str(paths.conf_dir()), version_base="1.3"):
        cfg = compose("oracle")
    out = tmp_path_factory.mktemp("demos") / "demos.npz"
    record(cfg, [load_object("cup_standin")], per_object=2, out=out, keep_failed=True)
    return out


@pytest.mark.parametrize("method", ["dexvip", "graff", "touch", "com", "noprior", "dapg"])
@pytest.mark.slow
def test_every_method_runs_the_smoke_experiment(method, tmp_path, demo_file):
    overrides = ["experiment=smoke", f"method={method}", "eval.after_training=false", "collector.total_frames=200"]
    if method == "dapg":
        overrides.append(f"method.demos={demo_file}")
    cfg = compose_config(*overrides)
    trainer = Trainer(cfg, tmp_path)
    try:
        summary = trainer.train()
    finally:
        trainer.close()
    assert summary["frames"] == 200
    record_ = json.loads((tmp_path / "metrics.jsonl").read_text().splitlines()[-1])
    expected_terms = {k for k in ("succ", "aff", "touch", "com", "pose") if getattr(cfg.reward, k)}
    assert {k[len("reward_"):] for k in record_ if k.startswith("reward_")} == expected_terms
    assert ("bc_nll" in record_) == (method == "dapg")


def _statistics(trainer):
    from dexvip.envs.normalization import normaliser_prefix

    state = trainer.env.transform.state_dict()
    return {k: v.clone() for k, v in state[normaliser_prefix(state) + "_extra_state"].items()}


@pytest.mark.slow
@pytest.mark.parametrize("std_from_demos", [True, False])
def test_dapg_starts_from_the_demonstrations_statistics_and_their_clone(tmp_path, demo_file, std_from_demos):
    """A new DAPG run: the normaliser's statistics move to the demonstrations' (count grows by their frames), then
    behaviour cloning fits their mean action and, with method.bc_std_from_demos, sets the std to theirs (else the
    std stays the initial one), before any frame is collected."""
    from dexvip.agents.bc import bc_mean_squared_error
    from dexvip.training.demos import load_demos

    cfg = compose_config("experiment=smoke", "method=dapg", f"method.demos={demo_file}", "collector.total_frames=200",
                         "eval.after_training=false", "method.bc_pretrain_epochs=3", "agent.model.learned_std=true",
                         f"method.bc_std_from_demos={str(std_from_demos).lower()}")
    assert (cfg.method.bc_weight_initial, cfg.method.bc_weight_decay, cfg.method.dapg_iteration_frames) == (0.01, 0.95, 40000)
    trainer = Trainer(cfg, tmp_path)
    try:
        demos = load_demos(demo_file, [load_object("cup_standin")])
        trainer.env.reset()
        before_stats = _statistics(trainer)
        before_error = bc_mean_squared_error(trainer.actor, trainer.bc.normalised(demos.frames)).item()
        before_std = trainer.actor.get_dist(trainer.bc.normalised(demos.frames)[:1].clone(False)).stddev[0].detach()
        trainer._pretrain_bc()
        after_stats = _statistics(trainer)
        counts = [k for k in after_stats if k.startswith("count")]
        assert all(int(after_stats[k] - before_stats[k]) == len(demos.frames) for k in counts)
        mean_joint_pos = demos.frames["joint_pos"].mean(0)
        weight = 1 - 0.9999 ** len(demos.frames)
        expected = before_stats["loc.-|-.joint_pos"] * (1 - weight) + mean_joint_pos * weight
        assert torch.allclose(after_stats["loc.-|-.joint_pos"], expected, atol=1e-5)
        normalised = trainer.bc.normalised(demos.frames)
        assert bc_mean_squared_error(trainer.actor, normalised).item() < 0.5 * before_error
        stddev = trainer.actor.get_dist(normalised[:1].clone(False)).stddev[0]
        expected_std = demos.frames["action"].std(dim=0).clamp_min(1e-3) if std_from_demos else before_std
        assert torch.allclose(stddev, expected_std, rtol=1e-4)
        # The collectors act with the clone.
        assert all(torch.equal(a, b) for a, b in zip(trainer.actor.parameters(), trainer.collection_actor.parameters()))
        summary = trainer.train()  # no second cloning
        assert summary["frames"] == 200
    finally:
        trainer.close()


@pytest.mark.slow
def test_bc_clones_and_is_evaluated_without_collecting_a_frame(tmp_path, demo_file):
    result = subprocess.run(
        [sys.executable, "-m", "dexvip.train", "experiment=smoke", "method=bc", f"method.demos={demo_file}",
         "method.bc_pretrain_epochs=2", "eval.after_training_episodes_per_object=1", f"hydra.run.dir={tmp_path}"],
        cwd=REPO, capture_output=True, text=True, timeout=300,
    )
    assert result.returncode == 0, result.stderr[-2000:]
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["frames"] == 0 and summary["complete"] is True
    assert 0.0 <= summary["evaluation"]["success"] <= 100.0
    assert len((tmp_path / "eval" / "episodes.csv").read_text().splitlines()) >= 2
    assert not (tmp_path / "metrics.jsonl").exists() or not (tmp_path / "metrics.jsonl").read_text().strip()
    assert (tmp_path / "checkpoints" / "last.pt").is_file()


@pytest.mark.slow
def test_dapg_behaviour_cloning_loss_falls_during_training(tmp_path, demo_file):
    result = subprocess.run(
        [sys.executable, "-m", "dexvip.train", "experiment=smoke", "method=dapg", f"method.demos={demo_file}",
         "method.bc_weight_initial=1.0", "agent.ppo.lr=1e-3", "collector.total_frames=1000",
         "eval.after_training=false", f"hydra.run.dir={tmp_path}"],
        cwd=REPO, capture_output=True, text=True, timeout=300,
    )
    assert result.returncode == 0, result.stderr[-2000:]
    nll = [json.loads(line)["bc_nll"] for line in (tmp_path / "metrics.jsonl").read_text().splitlines()]
    assert len(nll) == 5 and nll[-1] < nll[0] - 0.5


@pytest.mark.slow
def test_a_demo_file_of_the_wrong_shape_stops_before_training(tmp_path):
    bad = tmp_path / "bad.npz"
    np.savez(bad, version=np.array(1), objects=np.array(["cup"]), action=np.zeros((1, 5, 12), np.float32),
             joint_pos=np.zeros((1, 5, 30)), joint_vel=np.zeros((1, 5, 30)), touch=np.zeros((1, 5, 21)),
             hand_aff_dist=np.zeros((1, 5, 200)))
    with pytest.raises(DemoError, match="'action' has shape"):
        read_demo_file(bad)
    result = subprocess.run(
        [sys.executable, "-m", "dexvip.train", "experiment=smoke", "method=dapg", f"method.demos={bad}",
         f"hydra.run.dir={tmp_path / 'run'}"],
        cwd=REPO, capture_output=True, text=True, timeout=120,
    )
    assert result.returncode != 0 and "Traceback" not in result.stderr
    assert str(bad) in result.stderr and "'action' has shape" in result.stderr
    assert not (tmp_path / "run" / "metrics.jsonl").exists()


def test_objects_without_demos_borrow_the_most_similar_objects(demo_file):
    demos = load_demos(demo_file, [load_object("cup_standin"), load_object("wine_glass")])
    assert demos.source_of == {"cup_standin": "cup_standin", "wine_glass": "cup_standin"}
    assert most_similar(load_object("spoon"), ["cup_standin", "spatula", "apple_standin"]) == "spatula"
    assert demos.frames["action"].shape[1] == 30


def test_demos_of_another_action_mode_are_refused_naming_the_setting(demo_file):
    with pytest.raises(DemoError, match="absolute actions but env.action_mode=relative"):
        load_demos(demo_file, [load_object("cup_standin")], action_mode="relative")


def test_dapg_without_a_file_records_the_oracle_once_and_reuses_it(tmp_path, monkeypatch):
    """method.demos=null: the first run records (only lifting demonstrations kept), later runs read the cache;
    another world config is another cache entry."""
    import dexvip.training.demos as demos_module

    monkeypatch.setenv("DEXVIP_CACHE", str(tmp_path / "cache"))
    cfg = compose_config("experiment=smoke", "method=dapg", "env.episode_steps=200", "env.action_mode=absolute")
    assert cfg.method.demos is None
    assets = [load_object("door_knob")]
    lines: list[str] = []
    path = demos_module.cached_oracle_demos(cfg.env, assets, per_object=2, report=lines.append)
    assert path.parent == tmp_path / "cache" / "demos" and path.is_file()
    arrays = read_demo_file(path)
    kept = len(arrays["objects"])
    assert lines[0].startswith("DAPG: recording") and lines[1].split()[:2] == ["door_knob", f"{kept}/2"]
    assert list(arrays["objects"]) == ["door_knob"] * kept and arrays["lifted"].all()  # only lifting ones

    def no_recording(*args, **kwargs):
        raise AssertionError("recorded again although the demonstrations are cached")

    monkeypatch.setattr(demos_module, "record", no_recording)
    assert demos_module.cached_oracle_demos(cfg.env, assets, per_object=2, report=lines.append) == path
    with pytest.raises(AssertionError, match="recorded again"):
        demos_module.cached_oracle_demos(cfg.env, assets, per_object=3)
    other_world = compose_config("experiment=smoke", "env.episode_steps=200", "env.action_mode=absolute",
                                 "env.physics.object_mass=0.5")
    with pytest.raises(AssertionError, match="recorded again"):
        demos_module.cached_oracle_demos(other_world.env, assets, per_object=2)

    monkeypatch.undo()  # the real recorder again, cache included
    monkeypatch.setenv("DEXVIP_CACHE", str(tmp_path / "cache"))
    too_short = compose_config("experiment=smoke", "env.episode_steps=20", "env.action_mode=absolute")
    with pytest.raises(DemoError, match=r"lifted none of door_knob in 1 attempts.*episode_steps=20.*method\.demos"):
        demos_module.cached_oracle_demos(too_short.env, assets, per_object=1)
    assert sorted(p.name for p in (tmp_path / "cache" / "demos").iterdir()) == [path.name]  # nothing cached


@pytest.mark.slow
def test_unknown_method_or_reward_is_one_line(tmp_path):
    for override in ("method=nope", "reward=nope"):
        result = subprocess.run(
            [sys.executable, "-m", "dexvip.train", "experiment=smoke", override, f"hydra.run.dir={tmp_path}"],
            cwd=REPO, capture_output=True, text=True, timeout=120,
        )
        assert result.returncode != 0 and "Traceback" not in result.stderr
        assert override.split("=")[0] in result.stderr


@pytest.mark.parametrize("mode", ["absolute", "relative"])
def test_demos_are_recorded_in_the_world_of_the_training_overrides(tmp_path, mode, capsys):
    from dexvip.training.demos import main

    out = tmp_path / "demos.npz"
    main(["record", "experiment=smoke", f"env.action_mode={mode}", "--per-object", "1", "--keep-failed", "--out", str(out)])
    assert f"({mode} actions)" in capsys.readouterr().out
    assert str(read_demo_file(out)["action_mode"]) == mode
    # The training config's objects when --objects is not given; 50-step episodes of experiment=smoke.
    demos = load_demos(out, [load_object("mug_standin")], mode)
    assert demos.frames.batch_size[0] == 50


@pytest.mark.slow
def test_a_bad_record_override_is_one_line(tmp_path):
    result = subprocess.run([sys.executable, "-m", "dexvip.training.demos", "record", "env.action_mod=relative"],
                            cwd=REPO, capture_output=True, text=True, timeout=120)
    assert result.returncode != 0 and "Traceback" not in result.stderr
    assert "env.action_mod" in result.stderr
