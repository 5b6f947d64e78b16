"""Evaluate a trained policy with the paper's protocol: ``python -m dexvip.evaluate checkpoint=<run>/checkpoints/last.pt``.

Protocol (Sec. 4, Supp. E.2; constants in ``conf/eval``, metric definitions in :mod:`dexvip.metrics`):
``episodes_per_object`` episodes per object at yaws evenly spaced over [0°, 180°] (both ends included), the
policy's deterministic action (the Gaussian's mean), the noise the run was trained with unless ``noise=`` says
otherwise. Each episode is the training episode (``env.episode_steps`` steps, on which Success, Functionality,
Posture, lift and reward are measured) followed by the stability test: ``perturbation_force`` N on the object
along ±x, ±y, ±z in turn, ``perturbation_steps`` steps each, while the policy keeps acting. The world's time
limit is extended for that phase (``GraspEnvironment.set_time_limit_steps``); the task keeps its episode length.

The policy and the observation normaliser come from the checkpoint; the normaliser is frozen, so evaluation
leaves its statistics unchanged (training keeps one set of statistics for all its worlds, so it fits the
evaluation's batch of any size).

Episodes run batched over ``worlds`` worlds (one TorchRL step for all), optionally in ``workers`` processes;
each batch of episodes is seeded from (``seed``, batch index), so results do not depend on ``workers``.
Results go to ``<run>/eval/`` (or ``out_dir``): ``results.json`` (per object and overall, with the protocol
and the speed), ``per_object.csv``, ``episodes.csv`` (one row per episode) and ``final_poses.npz`` (the hand's
final joint angles, for the TSNE of the report). ``robustness.enabled=true`` adds the object mass × scale grid
(Supp. E.2) as ``robustness.json`` / ``robustness.csv``; ``video.episodes_per_object=k`` records the first
``k`` episodes of each object as mp4 in ``videos/``. ``sweep=<dir>`` evaluates every run of a sweep and prints
mean ± std over them.
"""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")  # before mujoco is imported; worker processes inherit it

import csv
import dataclasses
import json
import logging
import math
import multiprocessing
import time
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import field
from pathlib import Path
from typing import Any, Optional

import numpy as np
import torch
from omegaconf import MISSING, DictConfig, OmegaConf
from tensordict import TensorDictBase
from torchrl.envs import TransformedEnv, VecNormV2
from torchrl.envs.utils import ExplorationType, set_exploration_type, step_mdp

from dexvip import paths
from dexvip.checkpoint import CheckpointError, check_compatible, load_checkpoint
from dexvip.config import EvalConfig, NoiseConfig
from dexvip.errors import UserError
from dexvip.metrics import (
    DIRECTION_NAMES,
    METRICS,
    EpisodeResult,
    EpisodeTrace,
    Protocol,
    aggregate_summaries,
    score_episode,
    summarize,
    summarize_by_object,
)
from dexvip.seeds import EVALUATION_SEED_OFFSET, derived_seed
from dexvip.warning_filters import ignore_unavoidable_warnings

log = logging.getLogger("dexvip.evaluate")

RESULTS_NAME = "results.json"
EPISODES_NAME = "episodes.csv"
PER_OBJECT_NAME = "per_object.csv"
POSES_NAME = "final_poses.npz"
ROBUSTNESS_NAME = "robustness.json"


class EvaluationError(UserError):
    """Bad input to the evaluation (missing object, bad setting); the message is one line."""


# ----- config ---------------------------------------------------------------------------------------------
@dataclasses.dataclass
class VideoConfig:
    """Record the first ``episodes_per_object`` episodes of each object (0: none); frame size in pixels (even),
    playback frames/s, one frame every ``every`` control steps."""

    episodes_per_object: int = MISSING
    height: int = MISSING
    width: int = MISSING
    fps: int = MISSING
    every: int = MISSING


@dataclasses.dataclass
class RobustnessConfig:
    """Supp. E.2: evaluate at every object mass (kg) × scale (× the training size) of the grid."""

    enabled: bool = MISSING
    masses: list[float] = MISSING
    scales: list[float] = MISSING
    episodes_per_object: int = MISSING


@dataclasses.dataclass
class EvaluateConfig:
    """Schema of ``conf/evaluate.yaml``. ``noise``/``eval`` left null take the checkpoint's own."""

    checkpoint: Optional[str] = None
    sweep: Optional[str] = None
    episodes_per_object: Optional[int] = None
    only_objects: list[str] = field(default_factory=list)
    out_dir: Optional[str] = None
    expected_obs: Optional[str] = None
    seed: int = MISSING
    worlds: int = MISSING
    workers: Optional[int] = None
    stability: bool = MISSING
    priors_file: Optional[str] = None
    noise: Optional[NoiseConfig] = None
    eval: Optional[EvalConfig] = None
    video: VideoConfig = field(default_factory=VideoConfig)
    robustness: RobustnessConfig = field(default_factory=RobustnessConfig)


# ----- episodes -------------------------------------------------------------------------------------------
@dataclasses.dataclass(frozen=True)
class EpisodeSpec:
    """One evaluation episode: object (index into the run's object set, and name), its number, yaw (rad)."""

    object_index: int
    object_name: str
    episode: int
    yaw: float
    record: bool = False


def episode_schedule(
    object_names: Sequence[str], episodes_per_object: int, selected: Sequence[str] = (), record_per_object: int = 0
) -> list[EpisodeSpec]:
    """``episodes_per_object`` episodes per object (all of ``object_names``, or the ``selected`` ones) at yaws
    evenly spaced over [0, π] (0 alone for one episode)."""
    if episodes_per_object < 1:
        raise EvaluationError(f"episodes_per_object={episodes_per_object}: at least one episode per object")
    unknown = [name for name in selected if name not in object_names]
    if unknown:
        raise EvaluationError(
            f"object '{unknown[0]}' is not in the run's object set ({', '.join(object_names)})"
        )
    yaws = np.linspace(0.0, np.pi, episodes_per_object) if episodes_per_object > 1 else np.zeros(1)
    return [
        EpisodeSpec(index, name, k, float(yaw), record=k < record_per_object)
        for index, name in enumerate(object_names)
        if not selected or name in selected
        for k, yaw in enumerate(yaws)
    ]


# ----- environment ----------------------------------------------------------------------------------------
def observation_stats(transform_state: dict) -> dict | None:
    """The ``VecNormV2`` statistics in an env transform's ``state_dict`` (its extra-state layout: ``loc``, ``var``
    and ``count`` entries per key), or ``None`` if the run had no normaliser; raises if it
    has one that never saw an observation."""
    found = [value for key, value in transform_state.items()
             if key.endswith("._extra_state") and isinstance(value, dict) and any(k.startswith("loc") for k in value)]
    if found:
        return found[0]
    if any(key.endswith("._extra_state") and value == {} for key, value in transform_state.items()):
        raise CheckpointError("the checkpoint's observation normaliser has no statistics (no step was collected)")
    return None


def _container(node: Any) -> dict:
    """A plain dict of a config node, dataclass instance or mapping."""
    if dataclasses.is_dataclass(node):
        node = OmegaConf.structured(node)
    return OmegaConf.to_container(node, resolve=True) if OmegaConf.is_config(node) else dict(node)


def evaluation_world_config(cfg: DictConfig, noise: Any = None) -> DictConfig:
    """A copy of the run's config (resolved) with the evaluation's noise if given."""
    copy = OmegaConf.create(_container(cfg))
    if noise is not None:
        copy.noise = _container(noise)
    return copy


def build_env(
    cfg: DictConfig,
    protocol: Protocol,
    worlds: int,
    seed: int,
    stats: dict | None,
    object_scale: float = 1.0,
    object_mass: float | None = None,
) -> TransformedEnv:
    """An in-process env of ``worlds`` worlds with the run's transforms, the normaliser loaded and frozen, a
    time limit of ``protocol.total_steps`` steps. ``stats``: the
    run's normaliser statistics (:func:`observation_stats`)."""
    from dexvip.envs.factory import make_base_env, make_env_transforms

    normalize = bool(cfg.collector.normalize_observations)
    if normalize and stats is None:
        raise CheckpointError("the run normalises observations but no normaliser statistics were given")
    base = make_base_env(cfg, worlds, seed, object_scale=object_scale, object_mass=object_mass)
    for world in base.composer_envs:
        world.set_time_limit_steps(protocol.total_steps)
    env = TransformedEnv(base, make_env_transforms(cfg, normalize))
    if normalize:
        vecnorm = next(t for t in env.transform if isinstance(t, VecNormV2))
        # Training keeps one set of statistics for all worlds (``reduce_batch_dims``): it fits any batch size.
        state = {key: value.clone() for key, value in stats.items()}
        vecnorm.load_state_dict({"initialized": torch.tensor(True), "_extra_state": state})
        vecnorm.freeze()
    env.set_seed(seed)
    return env


# ----- policies -------------------------------------------------------------------------------------------
class ActorPolicy:
    """The actor's deterministic action (the Gaussian's mean). Pickles as its weights and model config, so a
    worker process rebuilds it."""

    def __init__(self, actor, model_cfg: Any, obs: str, image_size: int):
        self.actor = actor
        self._spec = (OmegaConf.to_container(model_cfg, resolve=True) if isinstance(model_cfg, DictConfig)
                      else dict(model_cfg), obs, image_size)

    def start(self, env: TransformedEnv) -> None:
        del env

    def __call__(self, tensordict: TensorDictBase, env: TransformedEnv) -> TensorDictBase:
        del env
        with set_exploration_type(ExplorationType.DETERMINISTIC):
            return self.actor(tensordict)

    def __getstate__(self):
        return {"spec": self._spec, "weights": {k: v.detach().clone() for k, v in self.actor.state_dict().items()}}

    def __setstate__(self, state):
        from dexvip.agents.models import make_actor_critic

        model_cfg, obs, image_size = state["spec"]
        actor, _ = make_actor_critic(OmegaConf.create(model_cfg), obs, 30, image_size)
        actor.load_state_dict(state["weights"])
        self.__init__(actor, model_cfg, obs, image_size)


class WorldPolicy:
    """A scripted controller per world: ``factory(task)`` gives a callable ``(physics) -> action`` in
    [-1, 1]^30 (e.g. ``lambda task: OraclePolicy(task, OracleParams())``), made anew for each batch of episodes.
    Reads the simulator, not the observations. ``factory`` must pickle to run in worker processes."""

    def __init__(self, factory: Callable):
        self.factory = factory
        self._controllers: list = []

    def start(self, env: TransformedEnv) -> None:
        self._controllers = [self.factory(world.task) for world in env.base_env.composer_envs]

    def __call__(self, tensordict: TensorDictBase, env: TransformedEnv) -> TensorDictBase:
        worlds = env.base_env.composer_envs
        actions = np.stack([control(world.physics) for control, world in zip(self._controllers, worlds)])
        tensordict.set("action", torch.as_tensor(actions, dtype=torch.float32))
        return tensordict


# ----- posture --------------------------------------------------------------------------------------------
@dataclasses.dataclass
class PostureJudge:
    """The Posture metric's joint error against the priors' target pose (``PoseReward.error``, in degrees).

    Without a priors file (or without a prior for an object) the error is ``None`` and a warning is logged
    once; Posture is then NaN.
    """

    priors_path: str | None
    pose_weights: dict

    def __post_init__(self):
        self._reward = None
        self._warned: set[str] = set()
        self._loaded = False

    def _load(self) -> None:
        self._loaded = True
        if not self.pose_weights:
            self._warn("*", "reward.pose_weights is empty: Posture is NaN")
            return
        if self.priors_path is None:
            self._warn("*", "no priors file configured (priors.path): Posture is NaN")
            return
        try:
            from dexvip.envs.factory import object_target_poses
            from dexvip.priors import load_priors
            from dexvip.rewards.terms import PoseReward

            priors = load_priors(self.priors_path)
        except (ImportError, OSError, ValueError) as error:
            self._warn("*", f"priors unavailable ({str(error).splitlines()[0]}): Posture is NaN")
            return
        self._reward = PoseReward(object_target_poses(priors), self.pose_weights, fraction=0.0)

    def _warn(self, key: str, message: str) -> None:
        if key not in self._warned:
            self._warned.add(key)
            log.warning(message)

    def error_deg(self, joint_pos: np.ndarray, object_name: str) -> float | None:
        if not self._loaded:
            self._load()
        if self._reward is None:
            return None
        try:
            return math.degrees(self._reward.error(joint_pos, object_name))
        except ValueError as error:  # PriorsFileError: no prior for this object
            self._warn(object_name, f"{str(error).splitlines()[0]}: Posture of '{object_name}' is NaN")
            return None

    def __getstate__(self):
        return {"priors_path": self.priors_path, "pose_weights": self.pose_weights}

    def __setstate__(self, state):
        self.__init__(**state)


def resolve_priors_path(path: str | None) -> str | None:
    """``path`` as given if it exists, else relative to the repository (the default path is relative)."""
    if path is None:
        return None
    candidate = Path(path).expanduser()
    if candidate.is_absolute() or candidate.exists():
        return str(candidate)
    in_repo = paths.repo_root() / candidate
    return str(in_repo if in_repo.exists() else candidate)


# ----- rollouts -------------------------------------------------------------------------------------------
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
    from dexvip.video import render_frame, write_mp4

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
                # Ground truth from the simulator: the observations may carry tracking and sensor noise.
                for i, world in enumerate(worlds):
                    if not diverged[i, :end].any():
                        final_dist[i] = world.task.quantities.hand_aff_dist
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


@dataclasses.dataclass(frozen=True)
class WorldSettings:
    """How to build the evaluation worlds: the run's config (a container), normaliser statistics, object
    scale and mass (None: the config's)."""

    cfg: dict
    observation_stats: dict | None
    object_scale: float = 1.0
    object_mass: float | None = None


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


# ----- output ---------------------------------------------------------------------------------------------
def _clean(value):
    """JSON-safe: NaN/inf as null, numpy scalars as Python numbers, containers recursively."""
    if isinstance(value, dict):
        return {k: _clean(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_clean(v) for v in value]
    if isinstance(value, (np.floating, float)):
        return float(value) if math.isfinite(value) else None
    if isinstance(value, (np.integer,)):
        return int(value)
    if isinstance(value, np.bool_):
        return bool(value)
    return value


def episode_rows(records: Sequence[EpisodeRecord]) -> list[dict]:
    return [
        {
            "object": r.spec.object_name,
            "episode": r.spec.episode,
            "yaw_deg": round(math.degrees(r.spec.yaw), 4),
            "success": int(r.result.success),
            "stable": "" if r.result.stable is None else int(r.result.stable),
            "functional": "" if r.result.functional is None else int(r.result.functional),
            "posture": "" if r.result.posture is None else round(r.result.posture, 4),
            "posture_error_deg": "" if r.result.posture_error_deg is None else round(r.result.posture_error_deg, 4),
            "hand_affordance_distance": "" if not math.isfinite(r.result.hand_affordance_distance)
            else round(r.result.hand_affordance_distance, 6),
            "lifted": int(r.result.lifted),
            "reward": round(r.result.reward, 6),
            "diverged": int(r.result.diverged),
            "grasped_steps": r.result.grasped_steps,
            "video": r.video or "",
        }
        for r in records
    ]


def _write_csv(path: Path, rows: list[dict]) -> None:
    with path.open("w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)


def summary_rows(per_object: dict, overall: dict) -> list[dict]:
    keys = ("episodes", *METRICS, "lift_rate", "episode_reward", "successes", "diverged")
    rows = [{"object": name, **{k: summary[k] for k in keys}} for name, summary in per_object.items()]
    rows.append({"object": "overall", **{k: overall[k] for k in keys}})
    return [{k: ("" if isinstance(v, float) and not math.isfinite(v) else v) for k, v in row.items()} for row in rows]


def write_evaluation(out_dir: Path, evaluation: Evaluation, run: dict) -> Path:
    """Write results.json, per_object.csv, episodes.csv and final_poses.npz to ``out_dir``."""
    out_dir.mkdir(parents=True, exist_ok=True)
    payload = {
        "run": run,
        "protocol": dataclasses.asdict(evaluation.protocol),
        "episodes": len(evaluation.records),
        "objects": list(evaluation.per_object),
        "overall": evaluation.overall,
        "per_object": evaluation.per_object,
        "seconds": evaluation.seconds,
        "episodes_per_second": evaluation.episodes_per_second,
        "steps_per_second": evaluation.episodes_per_second * evaluation.protocol.total_steps,
        "worlds": evaluation.worlds,
        "workers": evaluation.workers,
    }
    (out_dir / RESULTS_NAME).write_text(json.dumps(_clean(payload), indent=2))
    _write_csv(out_dir / PER_OBJECT_NAME, summary_rows(evaluation.per_object, evaluation.overall))
    _write_csv(out_dir / EPISODES_NAME, episode_rows(evaluation.records))
    np.savez(
        out_dir / POSES_NAME,
        joint_pos=np.stack([r.joint_pos for r in evaluation.records]),
        object=np.array([r.spec.object_name for r in evaluation.records]),
        success=np.array([r.result.success for r in evaluation.records]),
    )
    return out_dir


def _number(value: float, width: int, digits: int = 1) -> str:
    return f"{'nan':>{width}}" if value is None or not math.isfinite(value) else f"{value:>{width}.{digits}f}"


def format_table(per_object: dict, overall: dict) -> str:
    header = f"{'object':<16}{'episodes':>9}{'success':>9}{'stability':>10}{'function.':>10}{'posture':>9}" \
             f"{'lift':>7}{'reward':>10}{'diverged':>9}"
    lines = [header]
    for name, s in [*per_object.items(), ("overall", overall)]:
        lines.append(
            f"{name:<16}{s['episodes']:>9}{_number(s['success'], 9)}{_number(s['stability'], 10)}"
            f"{_number(s['functionality'], 10)}{_number(s['posture'], 9)}{_number(s['lift_rate'], 7)}"
            f"{_number(s['episode_reward'], 10, 2)}{s['diverged']:>9}"
        )
    return "\n".join(lines)


def summary_line(overall: dict) -> str:
    return " ".join(f"{key}={_number(overall[key], 0)}" for key in METRICS)


def speed_line(evaluation: Evaluation) -> str:
    n = len(evaluation.records)
    return (f"evaluated {n} episodes of {evaluation.protocol.total_steps} steps in {evaluation.seconds:.1f} s: "
            f"{evaluation.episodes_per_second:.2f} episodes/s, "
            f"{evaluation.episodes_per_second * evaluation.protocol.total_steps:.0f} steps/s "
            f"({evaluation.worlds} worlds x {evaluation.workers} workers)")


def report_evaluation(evaluation: Evaluation, out_dir: Path) -> None:
    print(format_table(evaluation.per_object, evaluation.overall))
    print(speed_line(evaluation))
    print(f"results: {out_dir}")


# ----- from a checkpoint or a trainer ---------------------------------------------------------------------
def _protocol(cfg: DictConfig, eval_cfg: Any, stability: bool) -> Protocol:
    try:
        return Protocol.from_config(eval_cfg, cfg.env.episode_steps, stability)
    except ValueError as error:
        raise EvaluationError(str(error)) from None


def run_description(cfg: DictConfig, noise_name: str, checkpoint: str | None, frames: int | None) -> dict:
    return {
        "checkpoint": checkpoint,
        "method": cfg.method.name,
        "obs": cfg.obs.name,
        "noise": noise_name,
        "trained_noise": cfg.noise.name,
        "seed": int(cfg.seed),
        "frames": frames,
        "objects": list(_object_names(cfg)),
        "priors": resolve_priors_path(cfg.priors.path),
    }


def _object_names(cfg: DictConfig) -> tuple[str, ...]:
    from dexvip.sim.world import load_assets

    return tuple(asset.name for asset in load_assets(cfg.objects))


def load_policy(checkpoint: str | os.PathLike, obs: str | None = None) -> tuple[DictConfig, ActorPolicy, dict, dict]:
    """The run config, deterministic policy, normaliser statistics and raw state of a checkpoint;
    one-line ``CheckpointError`` for a missing, torn or incompatible one."""
    from omegaconf.errors import OmegaConfBaseException

    from dexvip.agents.models import make_actor_critic
    from dexvip.config import Config

    state = load_checkpoint(checkpoint)
    try:
        # On the current schema, so fields added since the run was trained take their defaults.
        cfg = OmegaConf.merge(OmegaConf.structured(Config), state["config"])
        if obs is not None:
            check_compatible(state, obs, checkpoint)
        actor, _ = make_actor_critic(cfg.agent.model, cfg.obs.name, 30, cfg.obs.image_size)
        # The actor's parameters as the PPO loss holds them (ClipPPOLoss's state_dict, "actor_network_params.*").
        prefix = "actor_network_params."
        actor.load_state_dict({k[len(prefix):]: v for k, v in state["loss"].items() if k.startswith(prefix)})
        stats = observation_stats(state["env_transform"]) if cfg.collector.normalize_observations else None
    except CheckpointError:
        raise
    except (KeyError, RuntimeError, ValueError, TypeError, OmegaConfBaseException) as error:
        raise CheckpointError(
            f"checkpoint {checkpoint} does not match its own config or this code: {str(error).splitlines()[0]}"
        ) from None
    return cfg, ActorPolicy(actor, cfg.agent.model, cfg.obs.name, cfg.obs.image_size), stats, state


def default_out_dir(checkpoint: Path) -> Path:
    """``<run>/eval`` for ``<run>/checkpoints/<file>``, else ``eval`` beside the checkpoint."""
    parent = checkpoint.resolve().parent
    return (parent.parent if parent.name == "checkpoints" else parent) / "eval"


def evaluate_checkpoint(ecfg: EvaluateConfig, checkpoint: str | os.PathLike, out_dir: str | None = None) -> Evaluation:
    """Evaluate one checkpoint as configured by ``ecfg`` (``conf/evaluate.yaml``), write and print the results."""
    checkpoint = Path(checkpoint)
    cfg, policy, stats, state = load_policy(checkpoint, ecfg.expected_obs)
    world_cfg = evaluation_world_config(cfg, ecfg.noise)
    protocol = _protocol(cfg, ecfg.eval if ecfg.eval is not None else cfg.eval, ecfg.stability)
    n = ecfg.episodes_per_object if ecfg.episodes_per_object is not None else int(cfg.eval.episodes_per_object)
    names = _object_names(cfg)
    video = _video_settings(ecfg.video)
    specs = episode_schedule(names, n, list(ecfg.only_objects), ecfg.video.episodes_per_object if video else 0)
    posture = PostureJudge(resolve_priors_path(ecfg.priors_file or cfg.priors.path), dict(cfg.reward.pose_weights))
    out = Path(out_dir) if out_dir else default_out_dir(checkpoint)
    workers = ecfg.workers if ecfg.workers is not None else int(cfg.eval.workers)
    settings = WorldSettings(OmegaConf.to_container(world_cfg), stats)
    evaluation = evaluate_episodes(settings, policy, specs, protocol, posture, ecfg.worlds, workers, ecfg.seed,
                                   video, out / "videos")
    run = run_description(cfg, world_cfg.noise.name, str(checkpoint), int(state.get("frames", 0)))
    write_evaluation(out, evaluation, {**run, "eval_seed": ecfg.seed})
    report_evaluation(evaluation, out)
    if ecfg.robustness.enabled:
        grid = evaluate_robustness(settings, policy, names, protocol, posture, ecfg, workers)
        write_robustness(out, grid, run)
        print(format_robustness(grid))
    return evaluation


def _video_settings(video_cfg: Any):
    if not video_cfg.episodes_per_object:
        return None
    from dexvip.video import VideoSettings

    try:
        return VideoSettings(int(video_cfg.height), int(video_cfg.width), int(video_cfg.fps), int(video_cfg.every))
    except ValueError as error:
        raise EvaluationError(str(error)) from None


def evaluate_trainer(trainer, episodes_per_object: int) -> dict:
    """Evaluate a trainer's in-memory actor at the end of training, with its env's normaliser statistics and
    the noise it trained with, on ``episodes_per_object`` episodes per object (in process, one batch of worlds
    per ``collector.worlds_per_worker``). Writes ``<run>/eval/``, prints the table and the summary line, and
    returns the overall metrics (None where undefined) with the speed."""
    cfg = trainer.cfg
    stats = observation_stats(trainer.env.transform.state_dict()) if cfg.collector.normalize_observations else None
    protocol = _protocol(cfg, cfg.eval, stability=True)
    names = _object_names(cfg)
    specs = episode_schedule(names, episodes_per_object)
    posture = PostureJudge(resolve_priors_path(cfg.priors.path), dict(cfg.reward.pose_weights))
    policy = ActorPolicy(trainer.actor, cfg.agent.model, cfg.obs.name, cfg.obs.image_size)
    world_cfg = evaluation_world_config(cfg)
    settings = WorldSettings(OmegaConf.to_container(world_cfg), stats)
    evaluation = evaluate_episodes(settings, policy, specs, protocol, posture, int(cfg.collector.worlds_per_worker),
                                   1, int(cfg.seed))
    out = trainer.run_dir / "eval"
    run = run_description(cfg, cfg.noise.name, str(trainer.checkpoint_path), int(trainer.frames))
    write_evaluation(out, evaluation, {**run, "eval_seed": int(cfg.seed)})
    report_evaluation(evaluation, out)
    print(summary_line(evaluation.overall))
    return _clean({**evaluation.overall, "episodes_per_second": evaluation.episodes_per_second, "out_dir": str(out)})


# ----- robustness (Supp. E.2) -----------------------------------------------------------------------------
def evaluate_robustness(
    settings: WorldSettings, policy, names, protocol: Protocol, posture: PostureJudge, ecfg: EvaluateConfig,
    workers: int,
) -> dict:
    """Every (mass, scale) cell of ``ecfg.robustness``: overall and per-object metrics."""
    rob = ecfg.robustness
    specs = episode_schedule(names, int(rob.episodes_per_object), list(ecfg.only_objects))
    cells = []
    for mass in rob.masses:
        for scale in rob.scales:
            if not (mass > 0 and scale > 0):
                raise EvaluationError(f"robustness: masses and scales must be > 0, got mass {mass} scale {scale}")
            cell = dataclasses.replace(settings, object_scale=float(scale), object_mass=float(mass))
            evaluation = evaluate_episodes(cell, policy, specs, protocol, posture, ecfg.worlds, workers, ecfg.seed)
            cells.append({"mass": float(mass), "scale": float(scale), "overall": evaluation.overall,
                          "per_object": evaluation.per_object, "seconds": evaluation.seconds})
    return {"masses": [float(m) for m in rob.masses], "scales": [float(s) for s in rob.scales],
            "episodes_per_object": int(rob.episodes_per_object), "cells": cells}


def write_robustness(out_dir: Path, grid: dict, run: dict) -> None:
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / ROBUSTNESS_NAME).write_text(json.dumps(_clean({"run": run, **grid}), indent=2))
    rows = [{"mass": c["mass"], "scale": c["scale"], "episodes": c["overall"]["episodes"],
             **{k: c["overall"][k] for k in METRICS}} for c in grid["cells"]]
    _write_csv(out_dir / "robustness.csv", rows)


def format_robustness(grid: dict) -> str:
    scales = grid["scales"]
    lines = [f"success (%) by object mass (rows, kg) and scale (columns), {grid['episodes_per_object']} episodes "
             f"per object per cell", f"{'mass':>8}" + "".join(f"{s:>8.2f}" for s in scales)]
    for mass in grid["masses"]:
        row = {c["scale"]: c["overall"]["success"] for c in grid["cells"] if c["mass"] == mass}
        lines.append(f"{mass:>8.2f}" + "".join(_number(row[s], 8) for s in scales))
    return "\n".join(lines)


# ----- sweep ----------------------------------------------------------------------------------------------
def sweep_checkpoints(sweep: str | os.PathLike) -> list[Path]:
    root = Path(sweep)
    if not root.is_dir():
        raise EvaluationError(f"sweep dir not found: {root}")
    found = sorted(root.glob("**/checkpoints/last.pt"))
    if not found:
        raise EvaluationError(f"sweep dir {root} holds no run checkpoint (*/checkpoints/last.pt)")
    return found


def evaluate_sweep(ecfg: EvaluateConfig) -> dict:
    """Evaluate every run of ``ecfg.sweep`` (each into its own ``<run>/eval``) and print mean ± std over runs."""
    evaluations = []
    for checkpoint in sweep_checkpoints(ecfg.sweep):
        print(f"== {checkpoint}")
        evaluations.append(evaluate_checkpoint(ecfg, checkpoint))
    aggregate = aggregate_summaries([e.overall for e in evaluations])
    episodes = sum(len(e.records) for e in evaluations)
    print(f"over {len(evaluations)} runs ({episodes} episodes):")
    for key, value in aggregate.items():
        print(f"  {key:<15} {_number(value['mean'], 8, 2)} ± {_number(value['std'], 0, 2)}  (runs {value['runs']})")
    return {key: value["mean"] for key, value in aggregate.items()}


def run(ecfg: DictConfig) -> dict:
    """The entry point's body: one checkpoint or a sweep; bad input exits with one line."""
    ecfg = OmegaConf.to_object(ecfg)
    try:
        if (ecfg.checkpoint is None) == (ecfg.sweep is None):
            raise EvaluationError("give exactly one of checkpoint=<run>/checkpoints/last.pt or sweep=<dir>")
        if ecfg.sweep is not None:
            if ecfg.out_dir is not None:
                raise EvaluationError("out_dir is for one checkpoint: a sweep's runs write to their own <run>/eval")
            overall = evaluate_sweep(ecfg)
        else:
            overall = evaluate_checkpoint(ecfg, ecfg.checkpoint, ecfg.out_dir).overall
    except UserError as error:
        raise SystemExit(f"evaluate: {error}") from None
    print(summary_line(overall))
    return overall


SCHEMAS = {"evaluate_schema": EvaluateConfig}


def register_config() -> None:
    """Register the schema ``conf/evaluate.yaml`` extends."""
    from dexvip.cli import register_schemas

    register_schemas(SCHEMAS)


def main() -> None:
    from dexvip.cli import run_hydra

    run_hydra("evaluate", run, SCHEMAS)


if __name__ == "__main__":
    main()
