"""The config values checked where they enter: a declarative table of the numeric fields of the run config
(``dexvip.config``) and of the evaluation's (``dexvip.evaluation.config``) with their valid ranges, and the
rules that tie fields together (a batch that fills every world, a success window within the episode).

Training, the evaluation, the oracle's evaluation and the demonstrations check their config here at start,
so a value out of range stops the program with one line naming the key, the value and what is allowed
(``collector.workers=0: must be >= 1``) instead of a traceback deep in the simulator or the optimiser, or a
run that quietly does nothing (``collector.total_frames=-5``). Components keep their own invariants for
callers that build them directly; a rule a component already states (the relative action step of
``dexvip.sim.task.TaskConfig``, the object selection of ``dexvip.sim.world.object_specs``) is asked of the
component, not written here again.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import types
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from dexvip.errors import UserError

SEED_MAX = 2**31 - 1  # the world seeds (seed + i * worlds_per_worker) stay below NumPy's 2**32


class ConfigValueError(UserError):
    """A config value out of its range; the message names the key, the value and what is allowed."""


@dataclasses.dataclass(frozen=True)
class Limit:
    """The values a field accepts (``accepts``) and how a message says so (``allowed``, after "must be")."""

    accepts: Callable[[Any], bool]
    allowed: str


def at_least(low: float) -> Limit:
    """``low`` or more."""
    return Limit(lambda v: v >= low, f">= {low}")


def above(low: float) -> Limit:
    """More than ``low``."""
    return Limit(lambda v: v > low, f"> {low}")


def within(low: float, high: float, open_low: bool = False) -> Limit:
    """``[low, high]``, or ``(low, high]`` with ``open_low``."""
    if open_low:
        return Limit(lambda v: low < v <= high, f"in ({low}, {high}]")
    return Limit(lambda v: low <= v <= high, f"in [{low}, {high}]")


def one_of(*choices: Any) -> Limit:
    """One of ``choices``."""
    return Limit(lambda v: v in choices, "one of " + ", ".join(map(str, choices)))


# Any finite number (finiteness is checked for every number of the table).
FINITE = Limit(lambda v: True, "a finite number")
SEED = within(0, SEED_MAX)


def each(limit: Limit, count: int | None = None, nonempty: bool = False) -> Limit:
    """A list of finite numbers each within ``limit``: ``count`` of them if given, at least one with ``nonempty``."""

    def accepts(values) -> bool:
        sized = (count is None or len(values) == count) and (len(values) > 0 or not nonempty)
        return sized and all(_is_number(v) and limit.accepts(v) for v in values)

    size = f"{count} numbers" if count is not None else "a non-empty list" if nonempty else "a list"
    return Limit(accepts, f"{size}, each {limit.allowed}" if limit is not FINITE else size)


# ``[low, high]`` with ``low <= high``; ``[start, end]`` frames with ``0 <= start < end``.
ORDERED_PAIR = Limit(lambda v: len(v) == 2 and all(map(_is_number, v)) and v[0] <= v[1], "[low, high] with low <= high")
FRAME_SPAN = Limit(lambda v: len(v) == 2 and all(map(_is_number, v)) and 0 <= v[0] < v[1],
                   "[start, end] with 0 <= start < end")
RATE_SPAN = Limit(lambda v: len(v) == 2 and all(map(_is_number, v)) and 0 <= v[0] < v[1] <= 1,
                  "[low, high] with 0 <= low < high <= 1")


def optional(limit: Limit) -> Limit:
    """``null`` or a value within ``limit``."""
    return Limit(lambda v: v is None or limit.accepts(v), f"null or {limit.allowed}")


def _is_number(value: Any) -> bool:
    """A finite int or float (not a bool)."""
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


EVEN_FRAME_SIZE = Limit(lambda v: v >= 16 and v % 2 == 0, "even and >= 16")  # H.264 in yuv420p
RESUME = Limit(lambda v: v is True or v is False or v == "auto", "true, false or auto")

# The run config's fields with a range (``dexvip.config.Config``), by dotted key.
RUN_LIMITS: dict[str, Limit] = {
    "seed": SEED,
    "resume": RESUME,
    "checkpoint_interval": at_least(1),
    "checkpoints_kept": at_least(0),
    "env.episode_steps": at_least(1),
    "env.control_timestep": above(0),
    "env.physics_timestep": above(0),
    "env.yaw_range_deg": ORDERED_PAIR,
    "env.object_position": each(FINITE, count=2),
    "env.drop_height": at_least(0),
    "env.touch_threshold": at_least(0),
    "env.max_initial_penetration": at_least(0),
    "env.initial_hand_pose": optional(each(FINITE, count=30)),
    "env.camera_pos": each(FINITE, count=3),
    "env.camera_pitch_deg": FINITE,
    "env.camera_fovy_deg": Limit(lambda v: 0 < v < 180, "in (0, 180)"),
    "env.affordance_splat_radius": at_least(0),
    "env.physics.friction": each(at_least(0), count=3),
    "env.physics.wrist_damping": at_least(0),
    "env.physics.finger_damping": at_least(0),
    "env.physics.object_rotational_damping": at_least(0),
    "env.physics.object_mass": above(0),
    "env.physics.object_condim": one_of(1, 3, 4, 6),
    "env.physics.impratio": above(0),
    "env.physics.noslip_iterations": at_least(0),
    "obs.image_size": at_least(1),
    "obs.affordance": one_of("ground_truth", "predicted"),
    "noise.proprio_std": at_least(0),
    "noise.action_std": at_least(0),
    "noise.pixel_amplitude": within(0, 255),
    "noise.tracking_std": at_least(0),
    "noise.freeze_frames": at_least(0),
    "noise.freeze_prob": within(0, 1),
    "noise.ramp_frames": optional(FRAME_SPAN),
    "noise.ramp_success": optional(RATE_SPAN),
    "noise.ramp_success_episodes": at_least(1),
    "noise.ramp_success_deadline": optional(FRAME_SPAN),
    "object_sampling.episodes": at_least(1),
    "object_sampling.smoothing": above(0),
    **{f"reward.{term}": FINITE for term in ("succ", "aff", "pose", "touch", "com", "lift", "table", "reach")},
    "reward.lift_height": above(0),
    "reward.lift_on_table": within(0, 1),
    "reward.lift_on_table_from": optional(at_least(0)),
    "reward.lift_on_table_fade": at_least(0),
    "reward.reach_radius": at_least(0),
    "reward.aff_threshold": at_least(0),
    "reward.aff_distance_cap": optional(above(0)),
    "reward.aff_grasped_scale": at_least(0),
    "reward.aff_grasp_bonus": at_least(0),
    "reward.aff_grasp_radius": at_least(0),
    "reward.aff_grasp_falloff": above(0),
    "reward.touch_fraction_threshold": within(0, 1),
    "method.bc_weight_initial": at_least(0),
    "method.bc_weight_decay": within(0, 1),
    "method.dapg_iteration_frames": at_least(1),
    "method.bc_pretrain_epochs": at_least(0),
    "method.bc_pretrain_batch_size": at_least(1),
    "method.bc_pretrain_lr": above(0),
    "method.demos_per_object": at_least(1),
    "agent.model.cnn_channels": each(at_least(1), nonempty=True),
    "agent.model.cnn_kernels": each(at_least(1), nonempty=True),
    "agent.model.cnn_strides": each(at_least(1), nonempty=True),
    "agent.model.visual_embedding": at_least(1),
    "agent.model.motor_hidden": each(at_least(1), nonempty=True),
    "agent.model.head_hidden": each(at_least(1)),
    "agent.model.init_std": above(0),
    "agent.ppo.gamma": within(0, 1, open_low=True),
    "agent.ppo.lmbda": within(0, 1, open_low=True),
    "agent.ppo.clip_epsilon": above(0),
    "agent.ppo.epochs": at_least(1),
    "agent.ppo.minibatches": at_least(1),
    "agent.ppo.lr": above(0),
    "agent.ppo.entropy_coeff": at_least(0),
    "agent.ppo.critic_coeff": at_least(0),
    "agent.ppo.max_grad_norm": above(0),
    "agent.ppo.reward_scale": above(0),
    "agent.ppo.max_kl": optional(above(0)),
    "collector.total_frames": above(0),
    "collector.frames_per_batch": above(0),
    "collector.workers": at_least(1),
    "collector.worlds_per_worker": at_least(1),
    "collector.normalize_observations_until": optional(at_least(0)),
    "collector.update_threads": at_least(1),
    "collector.physics_threads": at_least(1),
    "collector.num_cpus": above(0),
    "collector.memory_gb": optional(above(0)),
    "eval.episodes_per_object": at_least(1),
    "eval.success_window": at_least(1),
    "eval.perturbation_force": at_least(0),
    "eval.perturbation_steps": at_least(0),
    "eval.functionality_threshold": above(0),
    "eval.posture_scale_deg": above(0),
    "eval.workers": at_least(1),
    "eval.after_training_episodes_per_object": at_least(1),
    "eval.select_from": at_least(1),
    "eval.selection_episodes_per_object": at_least(1),
}

# ``python -m dexvip.evaluate``'s own fields (``dexvip.evaluation.config.EvaluateConfig``).
EVALUATE_LIMITS: dict[str, Limit] = {
    "episodes_per_object": optional(at_least(1)),
    "worlds": at_least(1),
    "workers": optional(at_least(1)),
    "video.episodes_per_object": at_least(0),
    "video.height": EVEN_FRAME_SIZE,
    "video.width": EVEN_FRAME_SIZE,
    "video.fps": at_least(1),
    "video.every": at_least(1),
    "robustness.masses": each(above(0), nonempty=True),
    "robustness.scales": each(above(0), nonempty=True),
    "robustness.episodes_per_object": at_least(1),
}


def group_limits(group: str) -> dict[str, Limit]:
    """The entries of ``RUN_LIMITS`` under ``group`` (e.g. ``eval``)."""
    return {key: limit for key, limit in RUN_LIMITS.items() if key.startswith(f"{group}.")}


def _select(root: Any, key: str) -> Any:
    """The value at dotted ``key`` of a config node, dataclass instance or dict."""
    node = root
    for part in key.split("."):
        node = node[part] if isinstance(node, dict) else getattr(node, part)
    return node


def _text(value: Any) -> str:
    """A value as a message shows it: lists in brackets, strings quoted (``resume='maybe'``), booleans in lower case."""
    value = _plain(value)
    if isinstance(value, str):
        return repr(value)
    if isinstance(value, bool):
        return str(value).lower()
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_text(v) for v in value) + "]"
    return str(value)


def _plain(value: Any) -> Any:
    """Config lists as Python lists, so a limit sees ``len`` and items of any node type."""
    from omegaconf import ListConfig, OmegaConf

    return OmegaConf.to_container(value) if isinstance(value, ListConfig) else value


def limit_violation(key: str, value: Any, limit: Limit) -> str | None:
    """The one-line message for ``key=value`` outside ``limit``, or None."""
    value = _plain(value)
    if isinstance(value, float) and not math.isfinite(value):
        return f"{key}={value}: must be a finite number"
    if limit.accepts(value):
        return None
    return f"{key}={_text(value)}: must be {limit.allowed}"


Rule = Callable[[Any], "str | None"]


def check(root: Any, limits: dict[str, Limit], rules: Sequence[Rule] = (), where: str = "") -> None:
    """Raise a ``ConfigValueError`` (``where`` before the message) for the first field of ``root`` outside its
    limit, else for the first of ``rules`` that ``root`` breaks. The fields first: a rule may divide by one."""
    for key, limit in limits.items():
        message = limit_violation(key, _select(root, key), limit)
        if message:
            raise ConfigValueError(where + message)
    for rule in rules:
        message = rule(root)
        if message:
            raise ConfigValueError(where + message)


# ----- rules between fields of the run config --------------------------------------------------------------


def batch_fills_every_world(cfg) -> str | None:
    """A batch is the same number of steps of every world of every collector process."""
    collector = cfg.collector
    worlds = collector.workers * collector.worlds_per_worker
    if collector.frames_per_batch % worlds:
        return (f"collector.frames_per_batch={collector.frames_per_batch}: must be a multiple of "
                f"collector.workers * collector.worlds_per_worker = {worlds}")
    return None


def minibatches_divide_the_batch(cfg) -> str | None:
    """PPO splits each batch into ``minibatches`` equal minibatches."""
    minibatches, frames = cfg.agent.ppo.minibatches, cfg.collector.frames_per_batch
    if frames % minibatches:
        return f"agent.ppo.minibatches={minibatches}: must divide collector.frames_per_batch={frames}"
    return None


def control_step_is_whole_physics_steps(cfg) -> str | None:
    """MuJoCo steps ``control_timestep / physics_timestep`` times per control step: a whole number (dm_control's
    tolerance)."""
    control, physics = cfg.env.control_timestep, cfg.env.physics_timestep
    steps = control / physics
    if round(steps) < 1 or abs(steps - round(steps)) > 1e-6:
        return f"env.control_timestep={control}: must be a multiple of env.physics_timestep={physics}"
    return None


def action_step_fits_the_action_mode(cfg) -> str | None:
    """``TaskConfig``'s own check of ``env.relative_action_step`` under relative actions."""
    from dexvip.sim.world import task_config

    try:
        task_config(cfg.env, cfg.obs)
    except ValueError as error:
        return str(error)
    return None


def objects_selected(cfg) -> str | None:
    """At least one object: ``dexvip.sim.world.object_specs``'s own check (and a known object set)."""
    from dexvip.sim.world import object_specs

    try:
        object_specs(cfg.objects)
    except ValueError as error:
        return str(error)
    return None


def cnn_layers_match(cfg) -> str | None:
    """The visual encoder has one channel count, kernel and stride per convolution."""
    model = cfg.agent.model
    if cfg.obs.name == "visual" and not len(model.cnn_channels) == len(model.cnn_kernels) == len(model.cnn_strides):
        return (f"agent.model.cnn_channels={_text(model.cnn_channels)}, cnn_kernels={_text(model.cnn_kernels)} and "
                f"cnn_strides={_text(model.cnn_strides)}: must have one entry per layer each")
    return None


def smallest_image_size(kernels: Sequence[int], strides: Sequence[int]) -> int:
    """The smallest image side the unpadded convolutions of ``kernels`` and ``strides`` map to at least one pixel."""
    size = 1
    for kernel, stride in reversed(list(zip(kernels, strides, strict=True))):
        size = (size - 1) * stride + kernel
    return size


def images_fit_the_cnn(cfg) -> str | None:
    """The visual encoder's convolutions leave at least one pixel of ``obs.image_size`` images."""
    model = cfg.agent.model
    if cfg.obs.name != "visual":
        return None
    smallest = smallest_image_size(list(model.cnn_kernels), list(model.cnn_strides))
    if cfg.obs.image_size < smallest:
        return (f"obs.image_size={cfg.obs.image_size}: must be >= {smallest} for agent.model.cnn_kernels="
                f"{_text(model.cnn_kernels)} and cnn_strides={_text(model.cnn_strides)}")
    return None


def success_window_within_the_episode(cfg) -> str | None:
    """Success is judged on the last ``success_window`` steps of the episode."""
    window, steps = cfg.eval.success_window, cfg.env.episode_steps
    if window > steps:
        return f"eval.success_window={window}: must be in [1, env.episode_steps={steps}]"
    return None


def stability_test_has_steps(eval_cfg, why: str) -> str | None:
    """The stability test pushes the object ``perturbation_steps`` steps per direction: at least one."""
    if eval_cfg.perturbation_steps < 1:
        return f"eval.perturbation_steps={eval_cfg.perturbation_steps}: must be >= 1 for the stability test ({why})"
    return None


def after_training_stability(cfg) -> str | None:
    """The evaluation after training runs the stability test."""
    if cfg.eval.after_training:
        return stability_test_has_steps(cfg.eval, "eval.after_training=true runs it")
    return None


def selection_has_checkpoints(cfg) -> str | None:
    """``eval.select_from=k`` chooses among the newest ``k`` kept checkpoints: ``checkpoints_kept`` keeps them."""
    select_from, kept = cfg.eval.select_from, cfg.checkpoints_kept
    if select_from > 1 and kept < select_from:
        return f"eval.select_from={select_from}: needs checkpoints_kept >= {select_from} (got checkpoints_kept={kept})"
    return None


def pose_weights_are_levels(cfg) -> str | None:
    """R_pose and the Posture metric weigh the joint levels of ``JOINT_LEVELS``, each by a weight >= 0, not all 0."""
    from dexvip.rewards.terms import JOINT_LEVELS

    weights = dict(cfg.reward.pose_weights)
    unknown = sorted(set(weights) - set(JOINT_LEVELS))
    if unknown:
        return f"reward.pose_weights: unknown joint levels {unknown} (known: {', '.join(JOINT_LEVELS)})"
    for level, weight in weights.items():
        message = limit_violation(f"reward.pose_weights.{level}", weight, at_least(0))
        if message:
            return message
    if weights and not sum(weights.values()) > 0:
        return "reward.pose_weights: must not be all 0"
    return None


def predicted_affordance_has_a_model(cfg) -> str | None:
    """``obs.affordance=predicted`` predicts from the egocentric frame, with a model file that exists."""
    if cfg.obs.affordance != "predicted":
        return None
    if not cfg.obs.visual:
        return f"obs.affordance=predicted: obs={cfg.obs.name} has no camera (use obs=visual)"
    from dexvip.paths import resolve_in_repo

    path = resolve_in_repo(cfg.obs.affordance_model)
    if path is None or not Path(path).is_file():
        return (f"obs.affordance_model={cfg.obs.affordance_model}: no such file "
                "(python -m dexvip.affordance train writes one)")
    return None


RUN_RULES: tuple[Rule, ...] = (
    batch_fills_every_world,
    minibatches_divide_the_batch,
    control_step_is_whole_physics_steps,
    action_step_fits_the_action_mode,
    objects_selected,
    cnn_layers_match,
    images_fit_the_cnn,
    success_window_within_the_episode,
    after_training_stability,
    selection_has_checkpoints,
    pose_weights_are_levels,
    predicted_affordance_has_a_model,
)


def device_is_available(cfg) -> str | None:
    """Training runs on the CPU or on a CUDA device this machine has."""
    import torch

    try:
        device = torch.device(cfg.device)
    except RuntimeError:
        return f"device={cfg.device}: must be cpu or cuda[:<index>]"
    if device.type == "cpu" or (device.type == "cuda" and torch.cuda.is_available()):
        return None
    if device.type == "cuda":
        return f"device={cfg.device}: CUDA is not available here (use device=cpu)"
    return f"device={cfg.device}: must be cpu or cuda[:<index>]"


def ray_is_installed(cfg) -> str | None:
    """``collector=ray`` runs its workers on Ray, an optional dependency."""
    from dexvip.sim.world import choice_name
    from dexvip.training.ray_collection import ray_installed

    if choice_name(cfg.collector.backend) == "ray" and not ray_installed():
        return 'collector.backend=ray: Ray is not installed here (pip install -e ".[cluster]")'
    return None


# ----- what each entry point checks -----------------------------------------------------------------------


def check_run_config(cfg) -> None:
    """Every field of a run config (``conf/config.yaml`` and the command line) within its range and the rules
    between them: the world of the oracle's evaluation and of the demonstrations, and what training adds to it."""
    check(cfg, RUN_LIMITS, RUN_RULES)


def check_training_config(cfg) -> None:
    """``check_run_config``, a device this machine has and, for ``collector=ray``, Ray."""
    check(cfg, RUN_LIMITS, (*RUN_RULES, device_is_available, ray_is_installed))


def check_oracle_config(cfg) -> None:
    """``python -m dexvip.evaluation.oracle_lift``'s world (``env``, ``obs``, ``objects``) and its yaw count."""
    limits = {**group_limits("env"), **group_limits("obs"), "yaws": at_least(1), "oracle.trials": at_least(0)}
    check(cfg, limits, (control_step_is_whole_physics_steps, action_step_fits_the_action_mode, objects_selected))


def check_protocol(eval_cfg, env_cfg, stability: bool, where: str = "") -> None:
    """An evaluation's protocol (``eval`` of the command line, or of the run as its checkpoint holds it) on the
    run's episodes (``env_cfg.episode_steps``), with the stability test if ``stability``."""
    root = types.SimpleNamespace(eval=eval_cfg, env=env_cfg)
    rules = [success_window_within_the_episode]
    if stability:
        rules.append(lambda r: stability_test_has_steps(r.eval, "stability=false skips it"))
    check(root, group_limits("eval"), rules, where)


def check_evaluate_config(ecfg) -> None:
    """``python -m dexvip.evaluate``'s own fields, and the noise it was given (the run's is checked with it)."""
    check(ecfg, EVALUATE_LIMITS)
    if ecfg.noise is not None:
        check(types.SimpleNamespace(noise=ecfg.noise), group_limits("noise"))


def positive_int(text: str) -> int:
    """An ``argparse`` type: an integer >= 1."""
    value = int(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be >= 1, got {value}")
    return value
