"""Which of a run's checkpoints the after-training evaluation scores (``eval.select_from``): the final one, or
the one of highest validation success among the newest kept checkpoints, so that a run's result does not hang
on where in a fluctuating learning curve it stopped. Validation episodes use other yaws (the midpoints between
equal intervals of [0, π]) and other seeds than the test episodes, and skip the stability test.
"""

from __future__ import annotations

from pathlib import Path

from omegaconf import DictConfig, OmegaConf

from dexvip.evaluation.policies import load_policy
from dexvip.evaluation.posture import PostureJudge
from dexvip.evaluation.protocol import episode_schedule, evaluation_protocol, run_object_names
from dexvip.evaluation.rollout import evaluate_episodes
from dexvip.evaluation.worlds import WorldSettings, evaluation_world_config
from dexvip.training.checkpoint import kept_snapshots
from dexvip.training.seeds import derived_seed

# Offsets the validation episodes' seeds from the test episodes' (the same run seed seeds both).
SELECTION_SEED_OFFSET = 54_321


def selection_candidates(cfg: DictConfig, checkpoint_dir: Path) -> list[Path]:
    """The newest ``cfg.eval.select_from`` frame-stamped checkpoints of the run, oldest first (fewer if fewer
    were kept; none when ``select_from`` is 1)."""
    count = int(cfg.eval.select_from)
    return kept_snapshots(checkpoint_dir)[-count:] if count > 1 else []


def validation_success(cfg: DictConfig, checkpoint: Path) -> dict:
    """The success (%) of ``checkpoint``'s deterministic policy on the run's validation episodes
    (``eval.selection_episodes_per_object`` per object), with the checkpoint's frame count."""
    _, policy, stats, state = load_policy(checkpoint, cfg.obs.name)
    specs = episode_schedule(run_object_names(cfg), int(cfg.eval.selection_episodes_per_object), held_out=True)
    protocol = evaluation_protocol(cfg, cfg.eval, stability=False)
    posture = PostureJudge.of_run(cfg)
    settings = WorldSettings(OmegaConf.to_container(evaluation_world_config(cfg)), stats)
    evaluation = evaluate_episodes(settings, policy, specs, protocol, posture, int(cfg.collector.worlds_per_worker),
                                   1, derived_seed(int(cfg.seed), 0, SELECTION_SEED_OFFSET))
    return {"checkpoint": str(checkpoint), "frames": int(state["frames"]), "success": evaluation.overall["success"],
            "episodes": len(specs)}


def select_checkpoint(cfg: DictConfig, candidates: list[Path]) -> tuple[Path, list[dict]]:
    """The candidate of highest validation success (the later one on a tie) and every candidate's score."""
    scores = [validation_success(cfg, path) for path in candidates]
    best = max(range(len(scores)), key=lambda i: (scores[i]["success"], scores[i]["frames"]))
    return candidates[best], scores
