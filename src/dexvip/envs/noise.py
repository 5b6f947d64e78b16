"""Sensing and actuation noise as TorchRL transforms (paper Supp. A), active in training and evaluation.

One transform per noise source:

- :class:`ProprioceptiveNoise`: additive Gaussian on ``joint_pos`` (rad / m) and ``joint_vel`` (rad/s / m/s).
- :class:`ActuationNoise`: additive Gaussian on the ``action`` on its way to the env, clipped to [-1, 1].
  The policy's own (noise-free) action stays in the collected data, so PPO scores the action it sampled.
- :class:`PerceptionNoise`: integer pixel perturbation, uniform in [-amplitude, amplitude], on the uint8
  ``rgb`` image, clipped to [0, 255].
- :class:`TrackingNoise`: Gaussian on the tracked affordance points ``aff_points`` (m, world) plus tracking
  failures that freeze them for a fixed number of frames; ``hand_aff_dist`` is recomputed from the noisy
  points so the noise reaches the policy's distance input.

Randomness: every transform draws from torch's global RNG in the process it runs in, so the same
``torch.manual_seed(s)`` before the env's first reset gives the same noise. ``dexvip.envs.factory.make_env``
seeds it with the env's seed, so each collector process (``collector.workers`` > 1) draws its own
reproducible noise.

Place these transforms directly on the raw env, before any normalisation (``VecNormV2``): the noise scales
are in physical units (metres, radians, pixel levels, action units).

Two training curricula, placed before the noise transforms, scale every source (its standard deviations,
pixel amplitude and freeze probability) from 0 to its configured value: :class:`NoiseRamp` over a span of
training frames (``noise.ramp_frames``), :class:`SuccessNoiseRamp` as training success rises
(``noise.ramp_success``). At zero scale a source draws nothing, so until its noise starts a run is the
noise-free run. Evaluation builds no curriculum and always sees the full noise.

The noise-free values: :func:`true_state_copy`, placed before the noise transforms, keeps a copy of every
observation they change (of ``NOISED_KEYS``: the ``out_keys`` of the transforms built) under ``true_<key>``; a
critic that reads the true state (an asymmetric actor-critic, ``agent.model.critic_inputs=true_state``) reads
those copies.

Noise presets (``conf/noise``); Supp. A gives the heavy values except the actuation sigma:

=================  ======  =======  ============================================================
field              light   heavy    note
=================  ======  =======  ============================================================
proprio_std        0.005   0.01     rad, rad/s (paper: 0.01)
action_std         0.025   0.05     action units, actions in [-1, 1] (paper gives no value)
pixel_amplitude    2       5        pixel levels of 255 (paper: [-5, 5])
tracking_std       0.005   0.01     m (paper: 1 cm)
freeze_frames      20      20       control steps (paper: 20 frames)
freeze_prob        0.005   0.01     per fresh step (paper: "random intervals"); frozen share of steps
                                    p F / (1 + p F): 9% light, 17% heavy
=================  ======  =======  ============================================================
"""

from __future__ import annotations

from typing import Any

import torch
from tensordict import TensorDictBase
from torchrl.data import Bounded, Composite, Unbounded
from torchrl.envs.transforms import RenameTransform, Transform

from dexvip.envs.episode_success import GraspedRuns, update_success_rates
from dexvip.errors import UserError

OBS_TYPES = ("state", "visual")
# Every observation a noise transform below may change.
NOISED_KEYS = ("joint_pos", "joint_vel", "aff_points", "hand_aff_dist", "rgb")
TRUE_STATE_PREFIX = "true_"


def true_state_key(key: str) -> str:
    """The key of ``key``'s noise-free copy (``true_joint_pos``); a key no noise changes is its own."""
    return TRUE_STATE_PREFIX + key if key in NOISED_KEYS else key


def true_state_copy(keys) -> RenameTransform:
    """Copies each of ``keys`` (of ``NOISED_KEYS``) to its ``true_state_key``, at reset and every step: put it
    before the noise transforms, which then change the originals only."""
    keys = list(keys)
    return RenameTransform(in_keys=keys, out_keys=[true_state_key(k) for k in keys], create_copy=True)


class NoiseConfigError(UserError):
    """A noise parameter is out of its range."""


def _unbounded_specs(observation_spec: Composite, keys: list) -> Composite:
    """Replace the ``Bounded`` specs of ``keys`` by ``Unbounded`` ones: additive noise can leave any bound."""
    for key in keys:
        spec = observation_spec.get(key, None)
        if isinstance(spec, Bounded):
            observation_spec[key] = Unbounded(shape=spec.shape, device=spec.device, dtype=spec.dtype)
    return observation_spec


class _NoiseSchedule(Transform):
    """A training curriculum: the share ``scale`` in [0, 1] of the configured noise that applies now, read by
    every noise transform after it. Every reset and step also writes it as ``noise_scale`` (one per world),
    so the training logs show the noise each batch was collected under."""

    scale_key = "noise_scale"

    @property
    def scale(self) -> float:
        raise NotImplementedError

    def _write_scale(self, tensordict: TensorDictBase) -> TensorDictBase:
        tensordict.set(self.scale_key, torch.full((*tensordict.batch_size, 1), self.scale))
        return tensordict

    def _reset(self, tensordict: TensorDictBase, tensordict_reset: TensorDictBase) -> TensorDictBase:
        return self._write_scale(tensordict_reset)

    def transform_observation_spec(self, observation_spec: Composite) -> Composite:
        observation_spec[self.scale_key] = Unbounded(shape=(*observation_spec.shape, 1), device=observation_spec.device)
        return observation_spec


def _frame_share(frames: int, start: int, end: int) -> float:
    """0 up to ``start`` training frames, rising linearly to 1 at ``end``, 1 after."""
    return min(1.0, max(0.0, (frames - start) / (end - start)))


class NoiseRamp(_NoiseSchedule):
    """The share of the configured noise that applies now: 0 up to ``start`` training frames, rising linearly
    to 1 at ``end``, 1 after. It counts the env's steps (a persistent buffer, so checkpoints hold it and a
    resumed run continues the ramp); a step of this process's env is ``frames_per_step`` training frames (its
    worlds times the collector processes, which step alike)."""

    def __init__(self, start: int, end: int, frames_per_step: int):
        if not 0 <= start < end:
            raise NoiseConfigError(f"noise.ramp_frames must be [start, end] with 0 <= start < end, got [{start}, {end}]")
        super().__init__()
        self.start, self.end, self.frames_per_step = int(start), int(end), int(frames_per_step)
        self.register_buffer("steps", torch.zeros((), dtype=torch.long))

    @property
    def frames(self) -> int:
        return int(self.steps) * self.frames_per_step

    @property
    def scale(self) -> float:
        return _frame_share(self.frames, self.start, self.end)

    def _step(self, tensordict: TensorDictBase, next_tensordict: TensorDictBase) -> TensorDictBase:
        self.steps += 1
        return self._write_scale(next_tensordict)


class SuccessNoiseRamp(_NoiseSchedule):
    """The share of the configured noise that the policy has earned: 0 until the success rate of this process's
    recent training episodes reaches ``low``, rising linearly to 1 at ``high``; it never falls back, so a
    policy that struggles once the noise is on keeps training under it. An episode succeeds as training success
    counts it: ``grasped`` at each of its last ``window`` steps. The success rate is an exponential mean over
    episodes of horizon ``episodes``; it and the share are persistent buffers (checkpoints hold them, a resumed
    run continues). Each collector process judges its own worlds' episodes, as each counts its own normaliser
    statistics.

    With ``objects`` (the env's object count), the rate that opens the noise is the lowest of the objects' own
    success rates, each an exponential mean over that object's episodes: the noise waits until the policy
    grasps every object (a policy trained under noise before it grasps the hardest one may not learn it at all:
    results/noise_heavy.md).

    With ``deadline`` ([start, end] training frames; a step of this env is ``frames_per_step`` of them), the
    share is at least that of a :class:`NoiseRamp` over those frames: the noise comes by then even to a policy
    that never reaches ``low`` (the gate alone would leave such a run noise-free to its end). The step count
    is then a persistent buffer too.

    Performance-gated noise, as automatic domain randomisation widens its ranges when the policy succeeds: the
    noise comes once a grasp has been found and then stays (the paper trains under full noise throughout)."""

    def __init__(self, low: float, high: float, episodes: int, window: int, objects: int | None = None,
                 deadline: tuple[int, int] | None = None, frames_per_step: int | None = None):
        if not 0 <= low < high <= 1:
            raise NoiseConfigError(f"noise.ramp_success must be [low, high] with 0 <= low < high <= 1, got [{low}, {high}]")
        if int(episodes) != episodes or episodes < 1:
            raise NoiseConfigError(f"noise.ramp_success_episodes must be a positive integer, got {episodes}")
        super().__init__()
        self.low, self.high, self.episodes, self.window = float(low), float(high), int(episodes), int(window)
        self.objects = objects
        self.register_buffer("success_rate", torch.zeros(() if objects is None else (objects,), dtype=torch.float64))
        self.register_buffer("level", torch.zeros((), dtype=torch.float64))
        self._runs = GraspedRuns(window)
        self.deadline = None
        if deadline is not None:
            if not 0 <= deadline[0] < deadline[1]:
                raise NoiseConfigError("noise.ramp_success_deadline must be [start, end] with 0 <= start < end, "
                                       f"got {list(deadline)}")
            self.deadline, self.frames_per_step = (int(deadline[0]), int(deadline[1])), int(frames_per_step)
            self.register_buffer("steps", torch.zeros((), dtype=torch.long))

    @property
    def scale(self) -> float:
        return float(self.level)

    def _reset(self, tensordict: TensorDictBase, tensordict_reset: TensorDictBase) -> TensorDictBase:
        self._runs.reset(tensordict)
        return super()._reset(tensordict, tensordict_reset)

    def _step(self, tensordict: TensorDictBase, next_tensordict: TensorDictBase) -> TensorDictBase:
        done, succeeded = self._runs.step(next_tensordict)
        if done.any():
            rates = self.success_rate.view(-1)  # one rate, or one per object
            n = int(done.sum())
            objects = next_tensordict.get("object_index").reshape(-1)[done].tolist() if self.objects else [0] * n
            update_success_rates(rates, objects, succeeded.tolist(), self.episodes)
            rate = float(rates.min())
            earned = min(1.0, max(0.0, (rate - self.low) / (self.high - self.low)))
            self.level.fill_(max(float(self.level), earned))
        if self.deadline is not None:
            self.steps += 1
            due = _frame_share(int(self.steps) * self.frames_per_step, *self.deadline)
            self.level.fill_(max(float(self.level), due))
        return self._write_scale(next_tensordict)


class _RampedNoise:
    """A noise transform's share of its configured scale: the ramp's, or all of it without one. The ramp is
    held outside the module tree (a list), so its counter is in the state dict once, under the ramp itself."""

    _ramp: list

    def set_ramp(self, ramp: NoiseRamp | None) -> None:
        self._ramp = [ramp] if ramp is not None else []

    @property
    def ramp_scale(self) -> float:
        ramp = getattr(self, "_ramp", [])
        return ramp[0].scale if ramp else 1.0

    @property
    def silent(self) -> bool:
        """At zero scale a source changes nothing and draws no random numbers, so a run whose noise has not
        started is the noise-free run (the same random stream for the policy and the worlds)."""
        return self.ramp_scale == 0.0


class ProprioceptiveNoise(_RampedNoise, Transform):
    """Additive zero-mean Gaussian noise of standard deviation ``std`` on ``joint_pos`` and ``joint_vel``.

    Applied to every observation, including the one returned by reset. ``std`` is in the observations' own
    units (rad for hinges, m for the arm slides; per second for velocities).
    """

    def __init__(self, std: float):
        if not std > 0:
            raise NoiseConfigError(f"noise.proprio_std must be > 0, got {std}")
        super().__init__(in_keys=["joint_pos", "joint_vel"], out_keys=["joint_pos", "joint_vel"])
        self.std = float(std)

    def _apply_transform(self, obs: torch.Tensor) -> torch.Tensor:
        if self.silent:
            return obs
        return obs + self.std * self.ramp_scale * torch.randn_like(obs)

    def _reset(self, tensordict: TensorDictBase, tensordict_reset: TensorDictBase) -> TensorDictBase:
        return self._call(tensordict_reset)

    def transform_observation_spec(self, observation_spec: Composite) -> Composite:
        return _unbounded_specs(observation_spec, self.out_keys)


class ActuationNoise(_RampedNoise, Transform):
    """Additive zero-mean Gaussian noise of standard deviation ``std`` (action units) on the ``action``.

    Runs as an inverse transform: the env steps with ``clip(action + noise, -1, 1)`` while the collected data
    keeps the policy's action. The action spec is unchanged.
    """

    def __init__(self, std: float):
        if not std > 0:
            raise NoiseConfigError(f"noise.action_std must be > 0, got {std}")
        super().__init__(in_keys_inv=["action"], out_keys_inv=["action"])
        self.std = float(std)

    def _inv_apply_transform(self, action: torch.Tensor) -> torch.Tensor:
        if self.silent:
            return action
        return (action + self.std * self.ramp_scale * torch.randn_like(action)).clamp(-1.0, 1.0)


class PerceptionNoise(_RampedNoise, Transform):
    """Integer pixel noise, uniform in [-amplitude, amplitude], on the uint8 ``rgb`` image, clipped to [0, 255].

    Drawn independently for every pixel and channel; the image stays uint8.
    """

    def __init__(self, amplitude: int):
        if int(amplitude) != amplitude or not amplitude > 0:
            raise NoiseConfigError(f"noise.pixel_amplitude must be a positive integer, got {amplitude}")
        super().__init__(in_keys=["rgb"], out_keys=["rgb"])
        self.amplitude = int(amplitude)

    def _apply_transform(self, rgb: torch.Tensor) -> torch.Tensor:
        if rgb.dtype != torch.uint8:
            raise NoiseConfigError(f"PerceptionNoise expects a uint8 'rgb' observation, got {rgb.dtype}")
        amplitude = round(self.amplitude * self.ramp_scale)
        if amplitude == 0:
            return rgb
        noise = torch.randint(-amplitude, amplitude + 1, rgb.shape, dtype=torch.int16, device=rgb.device)
        return (rgb.to(torch.int16) + noise).clamp(0, 255).to(torch.uint8)

    def _reset(self, tensordict: TensorDictBase, tensordict_reset: TensorDictBase) -> TensorDictBase:
        return self._call(tensordict_reset)


def hand_affordance_distances(hand_points: torch.Tensor, aff_points: torch.Tensor) -> torch.Tensor:
    """Pairwise distances (m) between hand points (..., N, 3) and affordance points (..., M, 3).

    Returns (..., N * M), row-major: entry ``i * M + j`` is ``||hand_points[i] - aff_points[j]||``.
    """
    diff = hand_points.unsqueeze(-2) - aff_points.unsqueeze(-3)
    return diff.norm(dim=-1).flatten(-2)


class TrackingNoise(_RampedNoise, Transform):
    """Noisy object tracking: Gaussian noise on ``aff_points`` and tracking failures that freeze them.

    Every step, a tracker that is not frozen emits ``aff_points + N(0, std^2)`` (independent per coordinate,
    metres). After each such fresh emission, with probability ``freeze_prob`` the tracker freezes: the next
    ``freeze_frames`` steps emit that same value again, after which it emits fresh values. A freeze therefore
    lasts exactly ``freeze_frames`` steps and never chains directly into the next one. ``hand_aff_dist`` is
    recomputed from ``hand_points`` and the emitted points (see :func:`hand_affordance_distances`).

    The per-env tracker state (held points, frames left) lives in the transform, is shaped like the env's
    batch and is reset for the envs flagged by the ``"_reset"`` mask (all envs when the mask is absent).
    ``std = 0`` keeps only the freezes; ``freeze_prob = 0`` keeps only the Gaussian noise.
    """

    def __init__(self, std: float, freeze_frames: int, freeze_prob: float):
        if not std >= 0:
            raise NoiseConfigError(f"noise.tracking_std must be >= 0, got {std}")
        if int(freeze_frames) != freeze_frames or freeze_frames < 0:
            raise NoiseConfigError(f"noise.freeze_frames must be a non-negative integer, got {freeze_frames}")
        if not 0 <= freeze_prob <= 1:
            raise NoiseConfigError(f"noise.freeze_prob must be in [0, 1], got {freeze_prob}")
        super().__init__(in_keys=["aff_points", "hand_points"], out_keys=["aff_points", "hand_aff_dist"])
        self.std = float(std)
        self.freeze_frames = int(freeze_frames)
        self.freeze_prob = float(freeze_prob)
        self.register_buffer("_held_points", None, persistent=False)
        self.register_buffer("_frames_left", None, persistent=False)

    @property
    def reset_key(self):
        reset_keys = self.parent.reset_keys if self.parent is not None else ["_reset"]
        if len(reset_keys) != 1:
            raise NoiseConfigError(f"TrackingNoise needs an env with a single reset key, got {reset_keys}")
        return reset_keys[0]

    def _draw_freezes(self, batch_shape: torch.Size, device: torch.device) -> torch.Tensor:
        """Frames to freeze after a fresh emission: ``freeze_frames`` with probability ``freeze_prob``, else 0."""
        if self.silent:
            return torch.zeros(batch_shape, dtype=torch.long, device=device)
        starts = torch.rand(batch_shape, device=device) < self.freeze_prob * self.ramp_scale
        return starts.long() * self.freeze_frames

    def _emit(self, next_tensordict: TensorDictBase, held: torch.Tensor) -> torch.Tensor:
        """Write the emitted points (held ones where ``held``, fresh noisy ones elsewhere) and the distances."""
        clean = next_tensordict.get("aff_points")
        if self.silent:  # the env's own points and distances pass untouched
            self._held_points = clean
            return clean
        fresh = clean + self.std * self.ramp_scale * torch.randn_like(clean)
        points = torch.where(held[..., None, None], self._held_points, fresh)
        self._held_points = points
        next_tensordict.set("aff_points", points)
        next_tensordict.set("hand_aff_dist", hand_affordance_distances(next_tensordict.get("hand_points"), points))
        return points

    def _reset(self, tensordict: TensorDictBase, tensordict_reset: TensorDictBase) -> TensorDictBase:
        clean = tensordict_reset.get("aff_points")
        batch_shape = clean.shape[:-2]
        if self._held_points is None or self._held_points.shape != clean.shape:
            self._held_points = torch.zeros_like(clean)
            self._frames_left = torch.zeros(batch_shape, dtype=torch.long, device=clean.device)
        reset = tensordict.get(self.reset_key, None)
        if reset is None:
            reset = torch.ones(batch_shape, dtype=torch.bool, device=clean.device)
        else:
            reset = reset.reshape(*batch_shape, -1).any(-1)
        # Envs not being reset keep their state; TorchRL discards their entries of the reset output anyway.
        self._emit(tensordict_reset, held=~reset)
        self._frames_left = torch.where(reset, self._draw_freezes(batch_shape, clean.device), self._frames_left)
        return tensordict_reset

    def _step(self, tensordict: TensorDictBase, next_tensordict: TensorDictBase) -> TensorDictBase:
        if self._frames_left is None:
            raise RuntimeError("TrackingNoise: the env must be reset before it is stepped")
        frozen = self._frames_left > 0
        self._emit(next_tensordict, held=frozen)
        fresh_freezes = self._draw_freezes(frozen.shape, frozen.device)
        self._frames_left = torch.where(frozen, self._frames_left - 1, fresh_freezes)
        return next_tensordict

    def transform_observation_spec(self, observation_spec: Composite) -> Composite:
        return _unbounded_specs(observation_spec, self.out_keys)


def _training_schedule(
    noise_cfg: Any, frames_per_step: int | None, success_window: int | None, objects: int | None
) -> _NoiseSchedule | None:
    """The curriculum ``noise_cfg`` asks for in training (``ramp_frames`` or ``ramp_success``), if any."""
    ramp_frames = getattr(noise_cfg, "ramp_frames", None)
    ramp_success = getattr(noise_cfg, "ramp_success", None)
    if frames_per_step is not None and not ramp_success and getattr(noise_cfg, "ramp_success_deadline", None):
        raise NoiseConfigError("noise.ramp_success_deadline is set without noise.ramp_success: it is the success "
                               "gate's deadline (noise_schedule=success_every_object_deadline)")
    if frames_per_step is None or not (ramp_frames or ramp_success):
        return None
    if ramp_frames and ramp_success:
        raise NoiseConfigError("noise.ramp_frames and noise.ramp_success are both set (noise_schedule="
                               "success_every_object_deadline sets the second): choose one, e.g. noise_schedule=full noise.ramp_frames=[start,end]")
    if ramp_frames:
        if len(ramp_frames) != 2:
            raise NoiseConfigError(f"noise.ramp_frames must be [start, end] training frames, got {list(ramp_frames)}")
        return NoiseRamp(ramp_frames[0], ramp_frames[1], frames_per_step)
    if len(ramp_success) != 2:
        raise NoiseConfigError(f"noise.ramp_success must be [low, high] training success rates, got {list(ramp_success)}")
    if success_window is None:
        raise NoiseConfigError("noise.ramp_success needs the training success window (eval.success_window)")
    every_object = getattr(noise_cfg, "ramp_success_every_object", False)
    if every_object and not objects:
        raise NoiseConfigError("noise.ramp_success_every_object needs the training env's object count")
    deadline = getattr(noise_cfg, "ramp_success_deadline", None)
    if deadline is not None and len(deadline) != 2:
        raise NoiseConfigError(f"noise.ramp_success_deadline must be [start, end] training frames, got {list(deadline)}")
    return SuccessNoiseRamp(ramp_success[0], ramp_success[1], noise_cfg.ramp_success_episodes, success_window,
                            objects if every_object else None, tuple(deadline) if deadline is not None else None,
                            frames_per_step)


def make_noise_transforms(
    noise_cfg: Any,
    obs: str,
    frames_per_step: int | None = None,
    success_window: int | None = None,
    objects: int | None = None,
) -> list[Transform]:
    """The noise transforms enabled in ``noise_cfg``, for observation type ``obs`` ("state" or "visual").

    ``noise_cfg`` has the fields ``proprio_std``, ``action_std``, ``pixel_amplitude``, ``tracking_std``,
    ``freeze_frames`` and ``freeze_prob``; a value of 0 or None disables its source. Tracking noise is enabled
    when it has Gaussian noise or freezes (``freeze_frames`` and ``freeze_prob`` both non-zero). Perception
    noise is only built for ``obs="visual"`` (the state observation has no image).

    Training passes ``frames_per_step`` (training frames per step of this env) and ``success_window`` (the
    training success window, steps): with ``noise_cfg.ramp_frames`` set, a :class:`NoiseRamp` then comes first
    and scales the others; with ``noise_cfg.ramp_success``, a :class:`SuccessNoiseRamp` (per object with
    ``noise_cfg.ramp_success_every_object``: ``objects`` is the env's object count; by the training frames of
    ``noise_cfg.ramp_success_deadline`` at the latest, when set). Evaluation passes None: full noise.
    """
    if obs not in OBS_TYPES:
        raise NoiseConfigError(f"obs must be one of {OBS_TYPES}, got {obs!r}")
    transforms: list[Transform] = []
    if noise_cfg.proprio_std:
        transforms.append(ProprioceptiveNoise(noise_cfg.proprio_std))
    if noise_cfg.action_std:
        transforms.append(ActuationNoise(noise_cfg.action_std))
    if noise_cfg.pixel_amplitude and obs == "visual":
        transforms.append(PerceptionNoise(noise_cfg.pixel_amplitude))
    freezes = bool(noise_cfg.freeze_frames) and bool(noise_cfg.freeze_prob)
    if noise_cfg.tracking_std or freezes:
        transforms.append(
            TrackingNoise(
                std=noise_cfg.tracking_std or 0.0,
                freeze_frames=noise_cfg.freeze_frames if freezes else 0,
                freeze_prob=noise_cfg.freeze_prob if freezes else 0.0,
            )
        )
    ramp = _training_schedule(noise_cfg, frames_per_step, success_window, objects) if transforms else None
    if ramp is not None:
        for transform in transforms:
            transform.set_ramp(ramp)
        transforms.insert(0, ramp)
    return transforms
