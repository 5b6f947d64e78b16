"""Whole evaluations of training runs: one checkpoint as ``conf/evaluate.yaml`` configures it (the run's config
from the checkpoint, the command line's noise and protocol if given), a trainer's in-memory actor at the end of
training, or every run of a sweep with the mean ± std over them. Each writes its results to the run's ``eval/``
(or ``out_dir``) and prints the table; ``video.episodes_per_object=k`` records the first ``k`` episodes of each
object as mp4 in ``videos/``, ``robustness.enabled=true`` adds the robustness grid.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

from omegaconf import DictConfig, OmegaConf

from dexvip import paths
from dexvip.evaluation.config import EvaluateConfig, PolicyAction
from dexvip.evaluation.metrics import aggregate_summaries
from dexvip.evaluation.policies import ActorPolicy, load_policy
from dexvip.evaluation.posture import PostureJudge
from dexvip.evaluation.protocol import EvaluationError, episode_schedule, evaluation_protocol, run_object_names
from dexvip.evaluation.robustness import evaluate_robustness
from dexvip.evaluation.rollout import Evaluation, evaluate_episodes
from dexvip.evaluation.tables import format_robustness, format_sweep, report_evaluation, summary_line
from dexvip.evaluation.worlds import WorldSettings, evaluation_world_config, observation_stats, with_objects
from dexvip.evaluation.writers import UNSEEN_DIR_PREFIX, json_safe, write_evaluation, write_robustness
from dexvip.validation import check_protocol


def run_description(
    cfg: DictConfig, noise_name: str, checkpoint: str | None, frames: int | None, action: PolicyAction = PolicyAction.mean,
    trained_objects: tuple[str, ...] | None = None,
) -> dict:
    """What was evaluated; ``trained_objects``: the run's own objects where ``cfg`` evaluates on others
    (``objects=<option>``), so the results say which objects the policy never trained on."""
    objects = list(run_object_names(cfg))
    trained = objects if trained_objects is None else list(trained_objects)
    return {
        "checkpoint": checkpoint,
        "action": action.value,
        "method": cfg.method.name,
        "reward": cfg.reward.name,
        "method_reward": cfg.method.reward,
        "obs": cfg.obs.name,
        "noise": noise_name,
        "trained_noise": cfg.noise.name,
        # None for a run from before the group existed.
        "noise_schedule": OmegaConf.select(cfg, "noise_schedule.name", default=None),
        "seed": int(cfg.seed),
        "frames": frames,
        "objects": objects,
        "trained_objects": trained,
        "unseen_objects": [name for name in objects if name not in trained],
        "priors": paths.resolve_in_repo(cfg.priors.path),
    }


def default_out_dir(checkpoint: Path, objects: Any = None) -> Path:
    """``<run>/eval`` for ``<run>/checkpoints/<file>``, else ``eval`` beside the checkpoint; on another object set
    (``objects``: an ``objects=<option>`` config), ``eval-<set>`` (``eval-objects`` for a set of no name), so the
    evaluation on the run's own objects is kept beside it."""
    parent = checkpoint.resolve().parent
    name = "eval" if objects is None else UNSEEN_DIR_PREFIX + (objects.set or "objects")
    return (parent.parent if parent.name == "checkpoints" else parent) / name


def evaluate_checkpoint(ecfg: EvaluateConfig, checkpoint: str | os.PathLike, out_dir: str | None = None) -> Evaluation:
    """Evaluate one checkpoint as configured by ``ecfg`` (``conf/evaluate.yaml``), write and print the results."""
    checkpoint = Path(checkpoint)
    cfg, policy, stats, state = load_policy(checkpoint, ecfg.expected_obs, sample=ecfg.action is PolicyAction.sample)
    trained_objects = run_object_names(cfg)
    if ecfg.objects is not None:
        cfg = with_objects(cfg, ecfg.objects)
    world_cfg = evaluation_world_config(cfg, ecfg.noise)
    # An eval=<option> of the command line replaces the run's whole protocol, its episode count and workers too.
    eval_cfg = ecfg.eval if ecfg.eval is not None else cfg.eval
    check_protocol(eval_cfg, cfg.env, ecfg.stability, where="" if ecfg.eval is not None else f"checkpoint {checkpoint}: ")
    protocol = evaluation_protocol(cfg, eval_cfg, ecfg.stability)
    n = ecfg.episodes_per_object if ecfg.episodes_per_object is not None else int(eval_cfg.episodes_per_object)
    names = run_object_names(cfg)
    video = _video_settings(ecfg.video)
    specs = episode_schedule(names, n, list(ecfg.only_objects), ecfg.video.episodes_per_object if video else 0)
    posture = PostureJudge.of_run(cfg, ecfg.priors_file)
    out = Path(out_dir) if out_dir else default_out_dir(checkpoint, ecfg.objects)
    workers = ecfg.workers if ecfg.workers is not None else int(eval_cfg.workers)
    settings = WorldSettings(OmegaConf.to_container(world_cfg), stats)
    evaluation = evaluate_episodes(settings, policy, specs, protocol, posture, ecfg.worlds, workers, ecfg.seed,
                                   video, out / "videos")
    run = run_description(cfg, world_cfg.noise.name, str(checkpoint), int(state.get("frames", 0)), ecfg.action,
                          trained_objects)
    write_evaluation(out, evaluation, {**run, "eval_seed": ecfg.seed})
    report_evaluation(evaluation, out, run["unseen_objects"])
    if ecfg.robustness.enabled:
        grid = evaluate_robustness(settings, policy, names, protocol, posture, ecfg, workers)
        write_robustness(out, grid, run)
        print(format_robustness(grid))
    return evaluation


def _video_settings(video_cfg: Any):
    if not video_cfg.episodes_per_object:
        return None
    from dexvip.evaluation.video import VideoSettings

    try:
        return VideoSettings(int(video_cfg.height), int(video_cfg.width), int(video_cfg.fps), int(video_cfg.every))
    except ValueError as error:
        raise EvaluationError(str(error)) from None


def evaluate_trainer(trainer, episodes_per_object: int) -> dict:
    """Evaluate a run at the end of training, under the noise it trained with, on ``episodes_per_object``
    episodes per object (in process, one batch of worlds per ``collector.worlds_per_worker``): the trainer's
    in-memory actor (its CPU copy) with its env's normaliser statistics, or with ``eval.select_from`` > 1 the
    kept checkpoint :func:`~dexvip.evaluation.selection.select_checkpoint` picks (its scores in
    ``eval/selection.json``).
    Writes ``<run>/eval/``, prints the table and the summary line, and returns the overall metrics (None where
    undefined) with the speed."""
    from dexvip.evaluation.selection import select_checkpoint, selection_candidates

    cfg = trainer.cfg
    out = trainer.run_dir / "eval"
    candidates = selection_candidates(cfg, trainer.checkpoint_path.parent)
    selection = None
    if candidates:
        checkpoint, scores = select_checkpoint(cfg, candidates)
        _, policy, stats, state = load_policy(checkpoint, cfg.obs.name)
        frames = int(state["frames"])
        selection = {"chosen": str(checkpoint), "frames": frames, "candidates": scores}
        out.mkdir(parents=True, exist_ok=True)
        (out / "selection.json").write_text(json.dumps(json_safe(selection), indent=2))
        print("checkpoint selection (validation success %): " + ", ".join(
            f"{s['frames']} frames {s['success']:.1f}" for s in scores) + f" -> {frames} frames")
    else:
        checkpoint, frames = trainer.checkpoint_path, int(trainer.frames)
        stats = observation_stats(trainer.env.transform.state_dict()) if cfg.collector.normalize_observations else None
        policy = ActorPolicy(trainer.collection_actor, cfg.agent.model, cfg.obs.name, cfg.obs.image_size)
    protocol = evaluation_protocol(cfg, cfg.eval, stability=True)
    specs = episode_schedule(run_object_names(cfg), episodes_per_object)
    posture = PostureJudge.of_run(cfg)
    settings = WorldSettings(OmegaConf.to_container(evaluation_world_config(cfg)), stats)
    evaluation = evaluate_episodes(settings, policy, specs, protocol, posture, int(cfg.collector.worlds_per_worker),
                                   1, int(cfg.seed))
    run = run_description(cfg, cfg.noise.name, str(checkpoint), frames)
    write_evaluation(out, evaluation, {**run, "eval_seed": int(cfg.seed), "selection": selection})
    report_evaluation(evaluation, out)
    print(summary_line(evaluation.overall))
    return json_safe({**evaluation.overall, "episodes_per_second": evaluation.episodes_per_second, "out_dir": str(out)})


def run_policy_checkpoint(last: Path) -> Path:
    """The checkpoint a run's evaluation after training scored (``<run>/eval/selection.json``'s choice among the
    kept checkpoints, ``eval.select_from``), else ``<run>/checkpoints/last.pt`` itself: the run's policy."""
    selection = last.parent.parent / "eval" / "selection.json"
    if not selection.is_file():
        return last
    try:
        chosen = Path(json.loads(selection.read_text())["chosen"])
    except (OSError, json.JSONDecodeError, KeyError, TypeError) as error:
        raise EvaluationError(f"{selection}: not a checkpoint selection ({error})") from None
    if not chosen.is_file():
        # A run folder moved since training: its checkpoint has the same name under the run's checkpoints/.
        chosen = last.parent / chosen.name
    if not chosen.is_file():
        raise EvaluationError(f"{selection}: its chosen checkpoint {chosen.name} is not in {last.parent}")
    return chosen


def sweep_checkpoints(sweep: str | os.PathLike) -> list[Path]:
    """Each run's policy under ``sweep`` (:func:`run_policy_checkpoint`), in the order of the run folders."""
    root = Path(sweep)
    if not root.is_dir():
        raise EvaluationError(f"sweep dir not found: {root}")
    found = sorted(root.glob("**/checkpoints/last.pt"))
    if not found:
        raise EvaluationError(f"sweep dir {root} holds no run checkpoint (*/checkpoints/last.pt)")
    return [run_policy_checkpoint(last) for last in found]


def evaluate_sweep(ecfg: EvaluateConfig) -> dict:
    """Evaluate every run of ``ecfg.sweep`` (each into its own ``<run>/eval``, or ``<run>/eval-<set>`` on another
    object set) and print mean ± std over runs."""
    evaluations = []
    for checkpoint in sweep_checkpoints(ecfg.sweep):
        print(f"== {checkpoint}")
        evaluations.append(evaluate_checkpoint(ecfg, checkpoint))
    aggregate = aggregate_summaries([e.overall for e in evaluations])
    print(format_sweep(aggregate, len(evaluations), sum(len(e.records) for e in evaluations)))
    return {key: value["mean"] for key, value in aggregate.items()}
