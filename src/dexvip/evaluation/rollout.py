"""Running and scoring the evaluation's episodes: batches of episodes, one per world, stepped together (one TorchRL
step for all worlds) through the grasp phase and the stability test, with the simulator's ground truth recorded
for the metrics of :mod:`dexvip.evaluation.metrics` and, if asked, video frames; in this process or spread over ``workers``
processes. Each batch of episodes is seeded from (``seed``, batch index), so results do not depend on
``workers``.
"""

from __future__ import annotations

import dataclasses
import math
import multiprocessing
import time
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np
import torch
from omegaconf import OmegaConf
from torchrl.envs import TransformedEnv
from torchrl.envs.utils import step_mdp

from dexvip.evaluation.metrics import (
    DIRECTION_NAMES,
    EpisodeResult,
    EpisodeTrace,
    Protocol,
    score_episode,
    summarize,
    summarize_by_object,
)
from dexvip.evaluation.posture import PostureJudge
from dexvip.evaluation.protocol import EpisodeSpec, EvaluationError
from dexvip.evaluation.worlds import WorldSettings, build_env
from dexvip.training.seeds import EVALUATION_SEED_OFFSET, derived_seed
from dexvip.warning_filters import ignore_unavoidable_warnings


@dataclasses.dataclass
class EpisodeRecord:
    """One evaluated episode: what was run, its metrics, the final joint angles, and its video if any."""

    spec: EpisodeSpec
    result: EpisodeResult
    joint_pos: np.ndarray
    video: str | None = None


def run_batch(
    env: TransformedEnv,
    policy,
    specs: Sequence[EpisodeSpec],
    protocol: Protocol,
    posture: PostureJudge,
    video=None,
    video_dir: Path | None = None,
) -> list[EpisodeRecord]:
    """Run ``specs`` (at most one per world) to the end of the perturbation phase and score them."""
    from dexvip.evaluation.video import render_frame, write_mp4

    base = env.base_env
    worlds = base.composer_envs
    n = len(worlds)
    if not 0 < len(specs) <= n:
        raise ValueError(f"{len(specs)} episodes for {n} worlds")
    padded = list(specs) + [specs[-1]] * (n - len(specs))  # spare worlds repeat an episode, then are dropped
    base.select_next_episodes([s.object_index for s in padded], [s.yaw for s in padded])
    bodies = [world.physics.bind(world.task.objects.body).element_id for world in worlds]
    for world in worlds:
        world.physics.data.xfrc_applied[:] = 0.0
    steps, end = protocol.total_steps, protocol.episode_steps
    grasped = np.zeros((n, steps), bool)
    lifted = np.zeros((n, steps), bool)
    diverged = np.zeros((n, steps), bool)
    reward = np.zeros((n, steps), np.float64)
    final_dist = np.full((n, 10, 20), np.nan)
    final_joints = np.full((n, 30), np.nan)
    recorded = [i for i, s in enumerate(specs) if s.record and video is not None]
    frames: dict[int, list[np.ndarray]] = {i: [] for i in recorded}
    previous_total = np.zeros(n)
    with torch.no_grad():
        td = env.reset()
        policy.start(env)
        for t in range(steps):
            force = protocol.force_at(t)
            if force is not None:
                for world, body in zip(worlds, bodies):
                    world.physics.data.xfrc_applied[body, :3] = force
            td = policy(td, env)
            td = env.step(td)
            nxt = td["next"]
            grasped[:, t] = nxt["grasped"].reshape(n).numpy()
            lifted[:, t] = nxt["lifted"].reshape(n).numpy()
            diverged[:, t] = nxt["diverged"].reshape(n).numpy()
            # RewardSum's running total is the reward as defined; the step's "reward" may be scaled for the critic.
            total = nxt["episode_reward"].reshape(n).numpy()
            reward[:, t] = total - previous_total
            previous_total = total
            if t == end - 1:
                # Ground truth from the simulator: the observations may carry tracking and sensor noise, and
                # under obs.affordance=predicted the tracked points are the model's, not the object's.
                for i, world in enumerate(worlds):
                    if not diverged[i, :end].any():
                        final_dist[i] = world.task.quantities.true_hand_aff_dist
                        final_joints[i] = world.task.quantities.joint_pos
            for i in recorded:
                if t % video.every == 0:
                    phase = "grasp" if force is None else f"push {DIRECTION_NAMES[(t - end) // protocol.perturbation_steps]}"
                    caption = (f"{specs[i].object_name}  yaw {math.degrees(specs[i].yaw):.0f} deg\n"
                               f"step {t + 1}/{steps}  {phase}  {'grasped' if grasped[i, t] else ''}")
                    frames[i].append(render_frame(worlds[i].physics, video, caption))
            td = step_mdp(td)
    for world in worlds:
        world.physics.data.xfrc_applied[:] = 0.0
    records = []
    for i, spec in enumerate(specs):
        error = None if np.isnan(final_joints[i]).any() else posture.error_deg(final_joints[i], spec.object_name)
        trace = EpisodeTrace(
            object_name=spec.object_name, grasped=grasped[i], lifted=lifted[i], diverged=diverged[i],
            reward=reward[i], hand_aff_dist=final_dist[i], joint_pos=final_joints[i], posture_error_deg=error,
        )
        path = None
        if i in recorded:
            name = f"{spec.object_name}_{spec.episode:03d}_yaw{math.degrees(spec.yaw):03.0f}.mp4"
            path = str(write_mp4(video_dir / name, frames[i], video.fps))
        records.append(EpisodeRecord(spec, score_episode(trace, protocol), final_joints[i], path))
    return records


def run_batches(
    settings: WorldSettings,
    policy,
    batches: Sequence[tuple[int, Sequence[EpisodeSpec]]],
    worlds: int,
    seed: int,
    protocol: Protocol,
    posture: PostureJudge,
    video=None,
    video_dir: Path | None = None,
) -> list[EpisodeRecord]:
    """Build one env and run the numbered ``batches`` in it, each seeded from (``seed``, its number)."""
    cfg = OmegaConf.create(settings.cfg)
    env = build_env(cfg, protocol, worlds, seed, settings.observation_stats, settings.object_scale,
                    settings.object_mass)
    try:
        records = []
        for number, specs in batches:
            batch_seed = derived_seed(seed, number, EVALUATION_SEED_OFFSET)
            env.set_seed(batch_seed)
            torch.manual_seed(batch_seed)
            records += run_batch(env, policy, specs, protocol, posture, video, video_dir)
        return records
    finally:
        env.close()


def _worker(args) -> list[EpisodeRecord]:
    ignore_unavoidable_warnings()
    torch.set_num_threads(1)
    return run_batches(*args)


@dataclasses.dataclass
class Evaluation:
    """The episodes of an evaluation in schedule order, their summaries, and the wall time (s)."""

    records: list[EpisodeRecord]
    seconds: float
    worlds: int
    workers: int
    protocol: Protocol

    @property
    def results(self) -> list[EpisodeResult]:
        return [r.result for r in self.records]

    @property
    def overall(self) -> dict:
        return summarize(self.results)

    @property
    def per_object(self) -> dict:
        return summarize_by_object(self.results)

    @property
    def episodes_per_second(self) -> float:
        return len(self.records) / self.seconds if self.seconds > 0 else math.nan


def evaluate_episodes(
    settings: WorldSettings,
    policy,
    specs: Sequence[EpisodeSpec],
    protocol: Protocol,
    posture: PostureJudge,
    worlds: int,
    workers: int = 1,
    seed: int = 0,
    video=None,
    video_dir: Path | None = None,
) -> Evaluation:
    """Run every episode of ``specs``, ``worlds`` at a time, in this process or spread over ``workers``
    processes (batches dealt out in turn), and return them in schedule order."""
    if worlds < 1 or workers < 1:
        raise EvaluationError(f"worlds={worlds} and workers={workers} must be >= 1")
    worlds = min(worlds, len(specs))
    batches = [(k, specs[i : i + worlds]) for k, i in enumerate(range(0, len(specs), worlds))]
    workers = min(workers, len(batches))
    start = time.perf_counter()
    if workers == 1:
        records = run_batches(settings, policy, batches, worlds, seed, protocol, posture, video, video_dir)
    else:
        shards = [batches[w::workers] for w in range(workers)]
        context = multiprocessing.get_context("spawn")
        with ProcessPoolExecutor(workers, mp_context=context) as pool:
            parts = list(pool.map(_worker, [(settings, policy, shard, worlds, seed, protocol, posture, video, video_dir)
                                            for shard in shards]))
        by_spec = {(r.spec.object_index, r.spec.episode): r for part in parts for r in part}
        records = [by_spec[(s.object_index, s.episode)] for s in specs]
    return Evaluation(records, time.perf_counter() - start, worlds, workers, protocol)
