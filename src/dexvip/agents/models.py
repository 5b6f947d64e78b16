"""The DexVIP actor-critic (paper Sec. 3.1 and Sec. 4, "Implementation details").

A shared encoder turns an observation into an ``"embedding"``:

- visual encoder f_V: a CNN over rgb (uint8, scaled to [0, 1]), depth (m) and the affordance map stacked on
  channels (5 channels), three conv layers (paper: kernel sizes [8, 4, 3]) with ReLU, flattened, then a linear
  bottleneck (paper: 512-D) with ReLU;
- motor encoder f_M: an MLP (paper: [512, 512]) with ReLU over concat(joint_pos, joint_vel, hand_aff_dist, touch).

For ``obs="visual"`` the embedding is concat(f_V, f_M); for ``obs="state"`` f_V is dropped and the embedding is
f_M. The same encoder module (same parameters) sits in front of both heads, as in the paper ("concatenated
and fed to the actor and critic networks"):

- actor: head -> 30-D mean (no tanh), Gaussian with a state-independent standard deviation, fixed at
  ``init_std`` (paper: unit variance) or learned (``learned_std``, exp-parametrised log-std);
- critic: head -> ``"state_value"``.

Each head is its own MLP with ``head_hidden`` ReLU layers (none, the default: a linear layer); its last layer
is orthogonally initialised with a small gain for the mean (near-zero initial mean) and unit gain for the value.

Action bounds: the policy samples an unsquashed Gaussian (the paper's unit-variance Gaussian), so samples
leave [-1, 1]. The sampled action is stored as is (its log-probability stays exact for PPO) and the env clips
it to [-1, 1] before actuation (``ActuationNoise`` clips; without actuation noise the env must clip, e.g.
``ClipTransform(in_keys_inv=["action"], out_keys_inv=["action"], low=-1, high=1)``). The deterministic
(evaluation) action is the mean.

Inputs are used as the env delivers them (normalised by the env's ``VecNormV2``); only rgb is scaled here.
All modules accept any leading batch dimensions.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import torch
from tensordict import TensorDictBase
from tensordict.nn import (
    AddStateIndependentNormalScale,
    InteractionType,
    TensorDictModule,
    TensorDictModuleBase,
    TensorDictSequential,
)
from torch import nn
from torchrl.data import Bounded
from torchrl.modules import IndependentNormal, ProbabilisticActor, ValueOperator

from dexvip.errors import UserError

OBS_TYPES = ("state", "visual")
# Motor observations of the env: key -> shape of one world's entry (flattened into f_M's input). Two are
# not among the paper's inputs: ``ctrl_target`` (the actuator targets, rad or m), which under relative
# actions is state the policy cannot see otherwise (how far a finger's target has been pushed past the
# object it touches), and ``aff_points`` (the tracked affordance points, world frame, m, noised like the
# distances), which tell how high the object is.
MOTOR_SHAPES = {
    "joint_pos": (30,), "joint_vel": (30,), "hand_aff_dist": (200,), "touch": (21,), "ctrl_target": (30,),
    "aff_points": (20, 3),
}
MOTOR_WIDTHS = {key: math.prod(shape) for key, shape in MOTOR_SHAPES.items()}
# f_M's inputs in the paper (the default of ``model.motor_inputs``).
PAPER_MOTOR_INPUTS = ("joint_pos", "joint_vel", "hand_aff_dist", "touch")
# Image keys -> channels, stacked in this order.
VISUAL_INPUTS = {"rgb": 3, "depth": 1, "aff_map": 1}

# Orthogonal gains of the heads: a near-zero initial mean, a unit-scale initial value.
ACTOR_HEAD_GAIN = 0.01
CRITIC_HEAD_GAIN = 1.0


class ModelConfigError(UserError):
    """A model configuration value is invalid."""


def conv_output_size(size: int, kernels: list[int], strides: list[int]) -> int:
    """Spatial size after unpadded convolutions of the given kernel sizes and strides."""
    for kernel, stride in zip(kernels, strides, strict=True):
        size = (size - kernel) // stride + 1
    return size


class VisualEncoder(nn.Module):
    """f_V: CNN over (rgb / 255, depth, aff_map) stacked on channels -> ReLU(linear bottleneck).

    Args:
        channels, kernels, strides: one entry per conv layer (unpadded, each followed by ReLU).
        embedding_dim: size of the bottleneck.
        image_size: height and width of the square input images (pixels).
    """

    def __init__(
        self, channels: list[int], kernels: list[int], strides: list[int], embedding_dim: int, image_size: int
    ):
        super().__init__()
        if not len(channels) == len(kernels) == len(strides):
            raise ModelConfigError(
                f"model.cnn_channels, cnn_kernels and cnn_strides differ in length: {channels}, {kernels}, {strides}"
            )
        out_size = conv_output_size(image_size, kernels, strides)
        if out_size < 1:
            raise ModelConfigError(f"image_size {image_size} is too small for CNN kernels {kernels} strides {strides}")
        layers: list[nn.Module] = []
        in_channels = sum(VISUAL_INPUTS.values())
        for out_channels, kernel, stride in zip(channels, kernels, strides, strict=True):
            layers += [nn.Conv2d(in_channels, out_channels, kernel, stride), nn.ReLU()]
            in_channels = out_channels
        self.image_size = image_size
        self.conv = nn.Sequential(*layers)
        self.bottleneck = nn.Sequential(nn.Linear(in_channels * out_size * out_size, embedding_dim), nn.ReLU())

    def forward(self, rgb: torch.Tensor, depth: torch.Tensor, aff_map: torch.Tensor) -> torch.Tensor:
        images = torch.cat([rgb.float() / 255.0, depth, aff_map], dim=-3)
        if images.shape[-2:] != (self.image_size, self.image_size):
            raise ModelConfigError(
                f"the visual encoder was built for {self.image_size}x{self.image_size} images, "
                f"got {tuple(images.shape[-2:])}: set image_size to the env's camera size"
            )
        batch_shape = images.shape[:-3]
        features = self.conv(images.reshape(-1, *images.shape[-3:])).flatten(1)
        return self.bottleneck(features).reshape(*batch_shape, -1)


def motor_inputs(model_cfg: Any) -> list[str]:
    """The observation keys f_M reads (``model.motor_inputs``, the paper's four when the field is absent)."""
    keys = list(getattr(model_cfg, "motor_inputs", None) or PAPER_MOTOR_INPUTS)
    unknown = [k for k in keys if k not in MOTOR_WIDTHS]
    if unknown:
        raise ModelConfigError(f"agent.model.motor_inputs: unknown keys {unknown}; known: {list(MOTOR_WIDTHS)}")
    return keys


class MotorEncoder(nn.Module):
    """f_M: MLP with ReLU after every layer over the concatenated motor inputs (the paper's: joint_pos,
    joint_vel, hand_aff_dist, touch)."""

    def __init__(self, hidden: list[int], inputs: tuple[str, ...] = PAPER_MOTOR_INPUTS):
        super().__init__()
        if not hidden:
            raise ModelConfigError("model.motor_hidden must list at least one layer size")
        layers: list[nn.Module] = []
        in_features = sum(MOTOR_WIDTHS[k] for k in inputs)
        self._feature_dims = tuple(len(MOTOR_SHAPES[k]) for k in inputs)
        for out_features in hidden:
            layers += [nn.Linear(in_features, out_features), nn.ReLU()]
            in_features = out_features
        self.mlp = nn.Sequential(*layers)

    def forward(self, *motor_inputs: torch.Tensor) -> torch.Tensor:
        flat = [x.flatten(-dims) if dims > 1 else x for x, dims in zip(motor_inputs, self._feature_dims)]
        return self.mlp(torch.cat(flat, dim=-1))


class Concat(nn.Module):
    """Concatenates its inputs on the last dimension."""

    def forward(self, *inputs: torch.Tensor) -> torch.Tensor:
        return torch.cat(inputs, dim=-1)


def make_encoder(
    model_cfg: Any, obs: str, image_size: int, read_as: Mapping[str, str] | None = None
) -> tuple[TensorDictSequential, int]:
    """The encoder, writing ``"embedding"``, and the embedding size.

    ``model_cfg`` fields: ``motor_hidden``, ``motor_inputs`` (optional); for ``obs="visual"`` also ``cnn_channels``, ``cnn_kernels``,
    ``cnn_strides`` and ``visual_embedding`` (the f_V bottleneck size). ``read_as`` maps an input to the data
    key the encoder reads it from (e.g. ``joint_pos`` -> ``true_joint_pos``); unmapped inputs are read as is.
    """
    if obs not in OBS_TYPES:
        raise ModelConfigError(f"obs must be one of {OBS_TYPES}, got {obs!r}")
    read_as = dict(read_as or {})
    keys = lambda names: [read_as.get(name, name) for name in names]  # noqa: E731
    inputs = motor_inputs(model_cfg)
    motor = MotorEncoder(list(model_cfg.motor_hidden), tuple(inputs))
    motor_dim = model_cfg.motor_hidden[-1]
    if obs == "state":
        encoder = TensorDictSequential(TensorDictModule(motor, in_keys=keys(inputs), out_keys=["embedding"]))
        return encoder, motor_dim
    visual = VisualEncoder(
        list(model_cfg.cnn_channels),
        list(model_cfg.cnn_kernels),
        list(model_cfg.cnn_strides),
        model_cfg.visual_embedding,
        image_size,
    )
    encoder = TensorDictSequential(
        TensorDictModule(visual, in_keys=keys(VISUAL_INPUTS), out_keys=["visual_embedding"]),
        TensorDictModule(motor, in_keys=keys(inputs), out_keys=["motor_embedding"]),
        TensorDictModule(Concat(), in_keys=["visual_embedding", "motor_embedding"], out_keys=["embedding"]),
    )
    return encoder, model_cfg.visual_embedding + motor_dim


def make_head(in_features: int, hidden: list[int], out_features: int, gain: float) -> nn.Sequential:
    """MLP with ReLU after each ``hidden`` layer and a linear output layer, orthogonally initialised with ``gain``."""
    layers: list[nn.Module] = []
    for size in hidden:
        layers += [nn.Linear(in_features, size), nn.ReLU()]
        in_features = size
    output = nn.Linear(in_features, out_features)
    nn.init.orthogonal_(output.weight, gain=gain)
    nn.init.zeros_(output.bias)
    return nn.Sequential(*layers, output)


def make_actor_critic(
    model_cfg: Any,
    obs: str,
    action_dim: int = 30,
    image_size: int = 64,
    critic_reads: Mapping[str, str] | None = None,
    critic_shares_encoder: bool = False,
) -> tuple[ProbabilisticActor, TensorDictSequential]:
    """The actor and the critic, sharing one encoder (same module, same parameters), as in the paper.

    With ``critic_reads`` (input -> data key, e.g. ``joint_pos`` -> ``true_joint_pos``), the critic reads its
    inputs from those keys: an asymmetric actor-critic, whose critic sees the noise-free state the simulator
    knows while the actor sees the noisy observations. Its encoder is one of its own (same architecture, own
    parameters; ``agent.model.critic_inputs=true_state``) or, with ``critic_shares_encoder``, the actor's
    modules themselves run over the mapped keys (``true_state_shared_encoder``): the paper's shared
    encoder, learning from both losses, and where the true copies equal the observations the paper's critic
    exactly. The value only guides training; the policy that is evaluated or deployed reads the actor's
    observations alone.

    ``model_cfg`` fields: those of :func:`make_encoder`, plus ``head_hidden`` (hidden layer sizes of each
    head, may be empty), ``learned_std`` (bool), ``init_std`` (> 0, the policy's standard deviation, fixed
    or initial) and ``bounded_mean`` (bool: the mean passes through a tanh).

    The actor reads the observation keys and writes ``"loc"``, ``"scale"``, ``"action"`` (unsquashed Gaussian
    sample; the mean in deterministic mode) and ``"action_log_prob"``. The critic writes ``"state_value"``.
    Intermediate embeddings are not written to the caller's data.
    """
    if not model_cfg.init_std > 0:
        raise ModelConfigError(f"model.init_std must be > 0, got {model_cfg.init_std}")
    encoder, embedding_dim = make_encoder(model_cfg, obs, image_size)
    head_hidden = list(model_cfg.head_hidden)
    # A tanh keeps the mean inside the action box: outside it the env clips, the reward stops depending on the
    # mean and nothing pulls it back (the Gaussian's samples still reach beyond [-1, 1]).
    mean_head = make_head(embedding_dim, head_hidden, action_dim, ACTOR_HEAD_GAIN)
    if model_cfg.bounded_mean:
        mean_head = nn.Sequential(mean_head, nn.Tanh())
    actor_head = TensorDictModule(
        nn.Sequential(
            mean_head,
            AddStateIndependentNormalScale(
                action_dim,
                scale_mapping="exp",
                make_param=bool(model_cfg.learned_std),
                init_value=math.log(model_cfg.init_std),
            ),
        ),
        in_keys=["embedding"],
        out_keys=["loc", "scale"],
    )
    actor = _gaussian_actor(TensorDictSequential(encoder, actor_head, selected_out_keys=["loc", "scale"]), action_dim)
    value_head = ValueOperator(make_head(embedding_dim, head_hidden, 1, CRITIC_HEAD_GAIN), in_keys=["embedding"])
    if critic_reads is None:
        critic_encoder = encoder
    elif critic_shares_encoder:
        critic_encoder = _reading_from(encoder, critic_reads)
    else:
        critic_encoder = make_encoder(model_cfg, obs, image_size, critic_reads)[0]
    critic = TensorDictSequential(critic_encoder, value_head, selected_out_keys=["state_value"])
    return actor, critic


def _reading_from(encoder: TensorDictSequential, read_as: Mapping[str, str]) -> TensorDictSequential:
    """``encoder``'s own modules (same parameters) reading each input from ``read_as``'s key for it."""
    return TensorDictSequential(*(
        TensorDictModule(step.module, in_keys=[read_as.get(key, key) for key in step.in_keys], out_keys=step.out_keys)
        for step in encoder.module
    ))


def shares_encoder(actor: ProbabilisticActor, critic: TensorDictSequential) -> bool:
    """Whether ``make_actor_critic``'s critic runs the actor's encoder over the actor's inputs (the paper)."""
    return critic.module[0] is actor.module[0].module[0]


def encoder_rereads(actor: ProbabilisticActor, critic: TensorDictSequential) -> dict[str, str]:
    """The actor's input -> the critic's key for it, where ``make_actor_critic``'s critic runs the actor's
    encoder modules over other keys (``critic_shares_encoder``); empty otherwise."""
    actor_steps, critic_steps = actor.module[0].module[0].module, critic.module[0].module
    if len(actor_steps) != len(critic_steps) or any(a.module is not c.module for a, c in zip(actor_steps, critic_steps)):
        return {}
    return {
        mine: theirs
        for a, c in zip(actor_steps, critic_steps)
        for mine, theirs in zip(a.in_keys, c.in_keys)
        if mine != theirs
    }


def _gaussian_actor(module: TensorDictSequential, action_dim: int) -> ProbabilisticActor:
    """The unsquashed Gaussian policy over the ``"loc"`` and ``"scale"`` that ``module`` writes."""
    return ProbabilisticActor(
        module,
        in_keys=["loc", "scale"],
        spec=Bounded(-1.0, 1.0, (action_dim,)),
        distribution_class=IndependentNormal,
        return_log_prob=True,
        default_interaction_type=InteractionType.RANDOM,
    )


def single_pass_networks(
    actor: ProbabilisticActor, critic: TensorDictSequential
) -> tuple[ProbabilisticActor, TensorDictModule]:
    """The actor and critic of ``make_actor_critic`` as the PPO loss runs them on a minibatch: an actor that
    keeps the shared encoder's ``"embedding"`` in its output, and the critic's value head alone, which reads
    it. The encoder, nearly all of the model's compute, then runs once per minibatch instead of once per
    network (the shared-parameter note of TorchRL's ``ClipPPOLoss``). Same modules and parameters; the
    values are the same and the gradients equal up to float summation order (tested).

    A critic that runs the shared encoder over true-state copies (``encoder_rereads``) becomes
    ``ValueOverTrueState``: the single pass where a minibatch's copies equal the actor's inputs, a second
    pass of the encoder over the copies where they do not.

    The data handed to the loss must not hold an ``"embedding"`` (``make_actor_critic``'s actor does not
    write it).
    """
    encoder, actor_head = actor.module[0].module
    value_head = critic.module[-1]
    rereads = encoder_rereads(actor, critic)
    if rereads:
        value_head = ValueOverTrueState(critic.module[0], value_head, rereads)
    return _gaussian_actor(TensorDictSequential(encoder, actor_head), actor.spec["action"].shape[-1]), value_head


class ValueOverTrueState(TensorDictModuleBase):
    """The loss's critic of a shared encoder over true-state copies: the value head on the actor's
    ``"embedding"`` when every copy equals the input the actor read (no noise: the paper's single pass, bit
    for bit), else on ``true_encoder``'s pass over the copies (the encoder's parameters then learn from the
    critic loss through the true state). ``pairs``: actor input -> its copy's key."""

    def __init__(self, true_encoder: TensorDictSequential, value_head: TensorDictModule, pairs: Mapping[str, str]):
        super().__init__()
        self.true_encoder, self.value_head, self.pairs = true_encoder, value_head, dict(pairs)
        self.in_keys = ["embedding", *true_encoder.in_keys, *self.pairs]
        self.out_keys = list(value_head.out_keys)

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        if all(torch.equal(tensordict[mine], tensordict[theirs]) for mine, theirs in self.pairs.items()):
            return self.value_head(tensordict)
        values = self.value_head(self.true_encoder(tensordict.select(*self.true_encoder.in_keys)))
        return tensordict.update(values.select(*self.out_keys))


class _SampledGaussian(nn.Module):
    """The state policy's encoder and head in one module: (loc, scale, sampled action, its log-probability)."""

    def __init__(self, encoder: nn.Module, head: nn.Module):
        super().__init__()
        self.encoder, self.head = encoder, head

    def forward(self, *inputs: torch.Tensor) -> tuple[torch.Tensor, ...]:
        loc, scale = self.head(self.encoder(*inputs))
        distribution = IndependentNormal(loc, scale)
        action = distribution.rsample()
        return loc, scale, action, distribution.log_prob(action)


def collection_policy(actor: ProbabilisticActor) -> TensorDictModule | ProbabilisticActor:
    """The policy a collector runs at every step: for state observations, the actor's own modules in one
    ``TensorDictModule`` that samples as the actor does (``rsample`` of the same distribution, then its
    log-probability), without the actor's three levels of TensorDict modules around a 10-row MLP. Same
    parameters, same outputs bit for bit (tested). For visual observations, the actor itself.

    For collection only: it always samples (the collector's ``RANDOM`` exploration); evaluation uses the
    actor's mean.
    """
    encoder, actor_head = actor.module[0].module
    if len(encoder.module) != 1:
        return actor
    motor = encoder.module[0]
    return TensorDictModule(
        _SampledGaussian(motor.module, actor_head.module),
        in_keys=list(motor.in_keys),
        out_keys=["loc", "scale", "action", "action_log_prob"],
    )
