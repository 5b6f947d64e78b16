"""``python -m dexvip.evaluate`` and ``evaluate_trainer`` on a real smoke run; bad input; robustness; video; oracle."""

from __future__ import annotations

import csv
import json
import os
import pickle
import re
import subprocess
import sys

import numpy as np
import pytest
import torch
from hydra import compose, initialize_config_dir
from omegaconf import OmegaConf
from torchrl.envs import VecNormV2

from dexvip import paths
from dexvip.evaluation.cli import run
from dexvip.evaluation.config import register_config
from dexvip.evaluation.metrics import Protocol
from dexvip.evaluation.policies import ActorPolicy, WorldPolicy
from dexvip.evaluation.posture import PostureJudge
from dexvip.evaluation.protocol import EvaluationError, episode_schedule
from dexvip.evaluation.rollout import evaluate_episodes, run_batch
from dexvip.evaluation.worlds import WorldSettings, build_env, observation_stats
from dexvip.training.checkpoint import CheckpointError
from tests.conftest import compose_config, requires_render

SUMMARY_LINE = re.compile(r"^success=\S+ stability=\S+ functionality=\S+ posture=\S+$")


def evaluate_config(*overrides: str):
    register_config()
    with initialize_config_dir(config_dir=str(paths.conf_dir()), version_base="1.3"):
        return compose("evaluate", overrides=list(overrides))


def smoke_protocol(cfg, stability: bool = True) -> Protocol:
    return Protocol.from_config(cfg.eval, cfg.env.episode_steps, stability)


def test_evaluate_trainer_writes_results_and_prints_the_summary_line(trained, evaluated):
    summary, printed = evaluated
    assert SUMMARY_LINE.match(printed.strip().splitlines()[-1])
    assert "episodes/s" in printed
    assert summary["episodes"] == 2 and 0.0 <= summary["success"] <= 100.0 and summary["episodes_per_second"] > 0
    results = json.loads((trained.run_dir / "eval" / "results.json").read_text())
    assert results["run"]["method"] == "graff" and results["run"]["frames"] == trained.frames
    assert results["run"]["action"] == "mean"
    assert results["run"]["noise_schedule"] == trained.cfg.noise_schedule.name
    assert results["protocol"]["episode_steps"] == 50 and results["protocol"]["success_window"] == 10
    with open(trained.run_dir / "eval" / "episodes.csv") as handle:
        yaws = [float(row["yaw_deg"]) for row in csv.DictReader(handle)]
    assert yaws == [0.0, 180.0]
    poses = np.load(trained.run_dir / "eval" / "final_poses.npz")
    assert poses["joint_pos"].shape == (2, 30) and list(poses["object"]) == ["mug_standin", "mug_standin"]


def test_a_checkpoint_from_before_the_speed_and_object_sampling_groups_loads_with_their_defaults(trained, tmp_path):
    from dexvip.evaluation.policies import load_policy

    state = torch.load(trained.checkpoint_path, map_location="cpu", weights_only=False)
    state["config"].pop("speed")
    state["config"].pop("object_sampling")
    state["config"]["agent"]["ppo"].pop("advantage_per_epoch")
    torch.save(state, older := tmp_path / "older.pt")
    cfg = load_policy(older)[0]
    assert cfg.speed.name == "plain" and cfg.agent.ppo.advantage_per_epoch is True
    assert cfg.object_sampling.name == "uniform"
    assert cfg.env.physics.noslip_iterations == 20


def test_a_checkpoint_from_before_a_learner_setting_existed_is_evaluated(trained, tmp_path):
    """agent.ppo's settings shape training, not the policy: a checkpoint without the adaptive learning rate's
    (no schema default) loads and acts like the one with them."""
    from dexvip.evaluation.policies import load_policy

    state = torch.load(trained.checkpoint_path, map_location="cpu", weights_only=False)
    for key in ("lr_kl_target", "lr_factor", "lr_min"):
        state["config"]["agent"]["ppo"].pop(key)
    torch.save(state, older := tmp_path / "older.pt")
    cfg, policy, _, _ = load_policy(older)
    _, current, _, _ = load_policy(trained.checkpoint_path)
    assert OmegaConf.is_missing(cfg.agent.ppo, "lr_kl_target") and cfg.agent.ppo.lr == trained.cfg.agent.ppo.lr
    assert all(torch.equal(a, b) for a, b in zip(policy.actor.state_dict().values(), current.actor.state_dict().values()))


def test_a_composer_checkpoint_from_before_the_mjwarp_backend_is_evaluated(trained, tmp_path):
    """env.mjwarp's memory sizes have no schema default: a composer run trained before they existed is
    evaluated as it was trained; a missing key that shapes the world still fails (the older-schema tests)."""
    state = torch.load(trained.checkpoint_path, map_location="cpu", weights_only=False)
    state["config"]["env"].pop("mjwarp")
    torch.save(state, older := tmp_path / "older.pt")
    overall = run(evaluate_config(f"checkpoint={older}", f"out_dir={tmp_path / 'older'}", "episodes_per_object=1",
                                  "stability=false"))
    current = run(evaluate_config(f"checkpoint={trained.checkpoint_path}", f"out_dir={tmp_path / 'current'}",
                                  "episodes_per_object=1", "stability=false"))
    assert overall == current


def test_objects_evaluates_on_objects_never_trained_on_and_says_which(trained, tmp_path, capsys):
    """The smoke run trained on mug_standin alone; objects=quick evaluates it on the three quick stand-ins, and
    the results and the printout name them as never trained on."""
    quick = ["cup_standin", "door_knob_standin", "light_bulb_standin"]
    overall = run(evaluate_config(f"checkpoint={trained.checkpoint_path}", f"out_dir={tmp_path}", "objects=quick",
                                  "episodes_per_object=1", "stability=false"))
    results = json.loads((tmp_path / "results.json").read_text())
    assert results["run"]["objects"] == quick and results["run"]["trained_objects"] == ["mug_standin"]
    assert results["run"]["unseen_objects"] == quick and overall["episodes"] == 3
    with open(tmp_path / "episodes.csv") as handle:
        assert [row["object"] for row in csv.DictReader(handle)] == quick
    assert f"objects never trained on: {', '.join(quick)}; seen in training: none" in capsys.readouterr().out


def test_a_sweep_on_other_objects_scores_each_runs_chosen_checkpoint_beside_its_own_evaluation(trained, tmp_path):
    """sweep=<dir> objects=<set> evaluates the checkpoint each run's selection chose (found under the run's
    checkpoints/ when the folder moved since training) into <run>/eval-<set>, leaving <run>/eval alone; a
    selection naming a checkpoint that is not there is one line."""
    run_dir = tmp_path / "sweep" / "graff-seed0"
    (run_dir / "checkpoints").mkdir(parents=True)
    for name in ("last.pt", "ckpt_chosen.pt"):
        (run_dir / "checkpoints" / name).write_bytes(trained.checkpoint_path.read_bytes())
    (run_dir / "eval").mkdir()
    selection = run_dir / "eval" / "selection.json"
    selection.write_text(json.dumps({"chosen": "/elsewhere/graff-seed0/checkpoints/ckpt_chosen.pt"}))
    run(evaluate_config(f"sweep={tmp_path / 'sweep'}", "objects=quick", "episodes_per_object=1", "stability=false"))
    results = json.loads((run_dir / "eval-quick" / "results.json").read_text())
    assert results["run"]["checkpoint"] == str(run_dir / "checkpoints" / "ckpt_chosen.pt")
    assert results["run"]["unseen_objects"] == ["cup_standin", "door_knob_standin", "light_bulb_standin"]
    assert sorted(p.name for p in (run_dir / "eval").iterdir()) == ["selection.json"]
    selection.write_text(json.dumps({"chosen": "/elsewhere/ckpt_gone.pt"}))
    with pytest.raises(SystemExit, match=r"^evaluate: .*selection.json: its chosen checkpoint ckpt_gone.pt is not in "):
        run(evaluate_config(f"sweep={tmp_path / 'sweep'}", "objects=quick", "episodes_per_object=1"))


@pytest.mark.slow
def test_cli_evaluates_a_checkpoint_under_another_noise(trained, tmp_path):
    env = {**os.environ, "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}
    result = subprocess.run(
        [sys.executable, "-m", "dexvip.evaluate", f"checkpoint={trained.checkpoint_path}", "episodes_per_object=3",
         f"out_dir={tmp_path}", "noise=heavy", "worlds=3", "action=sample"],
        cwd=paths.repo_root(), capture_output=True, text=True, timeout=120, env=env,
    )
    assert result.returncode == 0, result.stderr[-2000:]
    lines = result.stdout.strip().splitlines()
    assert SUMMARY_LINE.match(lines[-1]), lines[-1]
    assert any(line.startswith("mug_standin") for line in lines) and any(line.startswith("overall") for line in lines)
    results = json.loads((tmp_path / "results.json").read_text())
    assert results["run"]["noise"] == "heavy" and results["run"]["trained_noise"] == "none"
    assert results["run"]["action"] == "sample"
    assert results["episodes"] == 3 and results["episodes_per_second"] > 0
    assert (tmp_path / "per_object.csv").read_text().splitlines()[-1].startswith("overall,3,")


def test_the_normaliser_is_the_trained_one_and_stays_frozen(trained):
    cfg = trained.cfg
    stats = observation_stats(trained.env.transform.state_dict())
    trained_loc = stats["loc.-|-.joint_pos"].reshape(-1, 30).mean(0)  # one set, or the mean of the worlds' sets
    protocol = smoke_protocol(cfg, stability=False)
    env = build_env(OmegaConf.create(OmegaConf.to_container(cfg, resolve=True)), protocol, 3, 0, stats)
    try:
        vecnorm = next(t for t in env.transform if isinstance(t, VecNormV2))
        before = {k: v.clone() for k, v in vecnorm.state_dict()["_extra_state"].items()}
        assert torch.allclose(before["loc.-|-.joint_pos"], trained_loc.expand_as(before["loc.-|-.joint_pos"]))
        specs = episode_schedule(("mug",), 3)
        run_batch(env, ActorPolicy(trained.actor, cfg.agent.model, "state", 64), specs, protocol,
                  PostureJudge(None, {}))
        after = vecnorm.state_dict()["_extra_state"]
        assert all(torch.equal(before[k], after[k]) for k in before)
        assert [w.task.episode_yaw for w in env.base_env.composer_envs] == pytest.approx([0, np.pi / 2, np.pi])
    finally:
        env.close()


@pytest.mark.parametrize("trained_noise, evaluated_noise", [("heavy", "none"), ("none", "heavy"), ("heavy", "heavy")])
def test_a_true_state_critics_run_is_evaluated_without_noise_free_copies(trained_noise, evaluated_noise):
    """Only the actor runs in evaluation: whatever copies the training env kept (of the observations its noise
    changed), the evaluation env keeps none, and its normaliser takes the trained statistics of the observations."""
    from dexvip.envs.factory import make_env
    from dexvip.evaluation.worlds import evaluation_world_config

    cfg = compose_config("experiment=smoke", f"noise={trained_noise}", "critic=asymmetric")
    training = make_env(cfg, 2, seed=0, normalize=True)
    td = training.reset()
    for _ in range(3):
        td = training.rand_step(td)["next"]
    stats = observation_stats(training.transform.state_dict())
    assert any(".-|-.true_" in name for name in stats) is (trained_noise == "heavy")
    noise = compose_config(f"noise={evaluated_noise}").noise
    env = build_env(evaluation_world_config(cfg, noise), smoke_protocol(cfg, stability=False), 2, 0, stats)
    try:
        assert not [key for key in env.reset().keys() if key.startswith("true_")]
        loaded = next(t for t in env.transform if isinstance(t, VecNormV2)).state_dict()["_extra_state"]
        assert sorted(loaded) == sorted(name for name in stats if ".-|-.true_" not in name)
        assert all(torch.equal(loaded[name], stats[name]) for name in loaded)
    finally:
        env.close()
        training.close()


def test_the_sampled_action_is_a_seeded_draw_from_the_gaussian_whose_mean_is_the_deterministic_action(trained):
    cfg = trained.cfg
    mean_policy = ActorPolicy(trained.actor, cfg.agent.model, "state", 64)
    # As a worker process rebuilds it.
    sampled = pickle.loads(pickle.dumps(ActorPolicy(trained.actor, cfg.agent.model, "state", 64, sample=True)))
    with torch.no_grad():
        observations = trained.env.reset()
        rows = observations.unsqueeze(0).expand(2000, *observations.batch_size).clone()
        deterministic = mean_policy(rows.clone(), trained.env)
        draws = []
        for _ in range(2):
            torch.manual_seed(7)
            draws.append(sampled(rows.clone(), trained.env))
    loc, scale = deterministic["loc"], deterministic["scale"]
    assert torch.equal(deterministic["action"], loc)
    assert torch.equal(draws[0]["action"], draws[1]["action"])
    z = (draws[0]["action"] - loc) / scale
    assert abs(float(z.mean())) < 0.02 and abs(float(z.std()) - 1.0) < 0.02


def test_statistics_refuse_a_normaliser_that_saw_nothing():
    assert observation_stats({"transforms.0.initialized": torch.tensor(False)}) is None
    with pytest.raises(CheckpointError, match="no statistics"):
        observation_stats({"transforms.0._extra_state": {}})


def test_schedule_spreads_yaws_over_0_to_180_degrees():
    specs = episode_schedule(("apple", "cup"), 5, selected=["cup"], record_per_object=2)
    assert [s.object_index for s in specs] == [1] * 5
    assert np.allclose(np.degrees([s.yaw for s in specs]), [0, 45, 90, 135, 180])
    assert [s.record for s in specs] == [True, True, False, False, False]
    with pytest.raises(EvaluationError, match="'bowl' is not in the run's object set"):
        episode_schedule(("apple", "cup"), 5, selected=["bowl"])


def _bad_input_cases(trained, tmp_path):
    torn = tmp_path / "torn.pt"
    torn.write_bytes(trained.checkpoint_path.read_bytes()[:1000])
    empty = tmp_path / "empty_sweep"
    empty.mkdir()
    checkpoint = f"checkpoint={trained.checkpoint_path}"
    return {
        "missing": ([f"checkpoint={tmp_path / 'nope.pt'}"], "checkpoint not found"),
        "torn": ([f"checkpoint={torn}"], "cannot be read"),
        "other observations": ([checkpoint, "expected_obs=visual"], "trained with obs=state, not obs=visual"),
        "unknown object": ([checkpoint, "only_objects=[teapot]"], "object 'teapot' is not in the run's object set"),
        "empty sweep": ([f"sweep={empty}"], "holds no run checkpoint"),
        "neither": ([], "give exactly one of checkpoint"),
    }


@pytest.mark.parametrize("case", ["missing", "torn", "other observations", "unknown object", "empty sweep", "neither"])
def test_bad_input_exits_with_one_line(trained, tmp_path, case):
    overrides, message = _bad_input_cases(trained, tmp_path)[case]
    with pytest.raises(SystemExit) as exit_info:
        run(evaluate_config(*overrides))
    text = str(exit_info.value.code)
    assert text.startswith("evaluate: ") and message in text and "\n" not in text


def test_robustness_grid_rescales_and_reweighs_the_object(trained, tmp_path, capsys):
    stats = observation_stats(trained.env.transform.state_dict())
    cfg = OmegaConf.create(OmegaConf.to_container(trained.cfg, resolve=True))
    protocol = smoke_protocol(cfg, stability=False)
    nominal, variant = (build_env(cfg, protocol, 1, 0, stats, scale, mass) for scale, mass in ((1.0, None), (1.2, 0.5)))
    try:
        extent = [np.ptp(np.concatenate(e.base_env.composer_envs[0].task.objects.active_asset.pieces), axis=0)
                  for e in (nominal, variant)]
        assert np.allclose(extent[1], 1.2 * extent[0])
        world = variant.base_env.composer_envs[0]
        assert world.physics.model.body_mass[world.physics.bind(world.task.objects.body).element_id] == pytest.approx(0.5)
    finally:
        nominal.close()
        variant.close()
    run(evaluate_config(f"checkpoint={trained.checkpoint_path}", f"out_dir={tmp_path}", "episodes_per_object=1",
                        "stability=false", "robustness.enabled=true", "robustness.masses=[0.5,1.5]",
                        "robustness.scales=[1.2]", "robustness.episodes_per_object=1"))
    grid = json.loads((tmp_path / "robustness.json").read_text())
    assert [(c["mass"], c["scale"]) for c in grid["cells"]] == [(0.5, 1.2), (1.5, 1.2)]
    assert all(c["overall"]["episodes"] == 1 for c in grid["cells"])
    assert "success (%) by object mass" in capsys.readouterr().out


@pytest.mark.slow
def test_an_eval_option_sets_the_episodes_and_the_workers_which_do_not_change_a_sampled_evaluation(trained, tmp_path):
    # The run was trained with the paper's 100 episodes per object and one worker (cfg.eval): the option wins.
    assert (trained.cfg.eval.episodes_per_object, trained.cfg.eval.workers) == (100, 1)

    def evaluate(name: str, workers: int, action: str) -> list[str]:
        run(evaluate_config(f"checkpoint={trained.checkpoint_path}", f"out_dir={tmp_path / name}", "eval=paper",
                            "eval.episodes_per_object=2", f"eval.workers={workers}", "worlds=1", "stability=false",
                            f"action={action}"))
        with open(tmp_path / name / "episodes.csv") as handle:
            return [row["reward"] for row in csv.DictReader(handle)]

    sampled = evaluate("two_workers", 2, "sample")
    results = json.loads((tmp_path / "two_workers" / "results.json").read_text())
    assert results["episodes"] == 2 and results["workers"] == 2
    assert results["protocol"]["success_window"] == 50  # the option's constants, not the smoke run's 10
    # Each batch of episodes is seeded from its number, wherever it runs: the same draws on one worker.
    assert evaluate("one_worker", 1, "sample") == sampled
    assert evaluate("mean", 1, "mean") != sampled


@requires_render
def test_video_of_an_episode_has_a_frame_every_few_steps(trained, tmp_path):
    import imageio.v3 as iio

    from dexvip.evaluation.video import VideoSettings

    cfg = trained.cfg
    protocol = smoke_protocol(cfg, stability=False)
    settings = WorldSettings(OmegaConf.to_container(cfg, resolve=True),
                             observation_stats(trained.env.transform.state_dict()))
    specs = episode_schedule(("mug",), 2, record_per_object=1)
    evaluation = evaluate_episodes(settings, ActorPolicy(trained.actor, cfg.agent.model, "state", 64), specs,
                                   protocol, PostureJudge(None, {}), worlds=2,
                                   video=VideoSettings(height=48, width=64, fps=25, every=5), video_dir=tmp_path)
    videos = [r.video for r in evaluation.records]
    assert videos[1] is None and videos[0].endswith("mug_000_yaw000.mp4")
    frames = iio.imread(videos[0])
    assert frames.shape == (protocol.total_steps // 5, 48, 64, 3)
    assert frames[:, :8, :40].mean() < frames[:, 20:].mean()  # the caption band is dark


@pytest.mark.slow
def test_scripted_oracle_succeeds_on_an_object_it_lifts():
    from dexvip.sim import oracle
    from dexvip.sim.objects import object_set

    cfg = compose_config("experiment=smoke", "method=graff", "objects=quick", "env.episode_steps=200",
                         "collector.normalize_observations=false")
    # The paper's protocol: grasped at each of the last 50 of 200 steps (the oracle lifts from 0.57 of the episode).
    protocol = Protocol(200, 50, 1.0, 10, 0.03, 45.0)
    specs = episode_schedule(object_set("quick"), 1)
    policy = WorldPolicy(lambda task: oracle.OraclePolicy(task, oracle.OracleParams()))
    evaluation = evaluate_episodes(WorldSettings(OmegaConf.to_container(cfg, resolve=True), None), policy, specs,
                                   protocol, PostureJudge(None, {}), worlds=len(specs))
    lifted = [r.spec.object_name for r in evaluation.records if r.result.lifted]
    assert lifted, "the oracle lifted none of the quick objects"
    assert all(evaluation.per_object[name]["success"] > 0 for name in lifted)


def test_the_oracle_evaluated_as_a_policy_scores_functionality_on_the_object_it_grasps_by_its_region(tmp_path, capsys):
    """The metric's reference: the oracle grasps the real door knob at its affordance region (it lifts it at
    every yaw), so Functionality must see it."""
    import json

    from dexvip.evaluation.oracle import main

    main(["experiment=smoke", "objects=custom", "objects.names=[door_knob]", "env.episode_steps=200",
          "env.action_mode=absolute", "--episodes-per-object", "1", "--out", str(tmp_path)])
    assert capsys.readouterr().out.strip().splitlines()[-1].startswith("success=100.0")
    result = json.loads((tmp_path / "results.json").read_text())
    assert result["run"]["policy"] == "oracle" and result["run"]["action_mode"] == "absolute"
    door_knob = result["per_object"]["door_knob"]
    assert door_knob["success"] == 100.0 and door_knob["functionality"] == 100.0
    assert 0.0 < door_knob["posture"] <= 100.0
