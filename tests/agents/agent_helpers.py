"""Helpers for the agent tests: paper-sized configs and synthetic observations / rollouts."""

from __future__ import annotations

from types import SimpleNamespace

import torch
from tensordict import TensorDict

from dexvip.agents.models import MOTOR_SHAPES

IMAGE = 64


def paper_model_cfg(**overrides) -> SimpleNamespace:
    """Sec. 4: CNN kernels [8, 4, 3], 512-D bottleneck, motor MLP [512, 512]; unit-variance policy."""
    cfg = dict(
        cnn_channels=[32, 64, 32],
        cnn_kernels=[8, 4, 3],
        cnn_strides=[4, 2, 1],
        visual_embedding=512,
        motor_hidden=[512, 512],
        head_hidden=[],
        learned_std=False,
        init_std=1.0,
        bounded_mean=False,
    )
    cfg.update(overrides)
    return SimpleNamespace(**cfg)


def paper_ppo_cfg(**overrides) -> SimpleNamespace:
    cfg = dict(gamma=0.99, lmbda=0.95, clip_epsilon=0.2, entropy_coeff=1e-3, critic_coeff=0.5, normalize_advantage=True,
               critic_loss="l2")
    cfg.update(overrides)
    return SimpleNamespace(**cfg)


def random_obs(batch_size, obs: str) -> TensorDict:
    b = tuple(batch_size)
    data = {key: torch.randn(*b, *shape) for key, shape in MOTOR_SHAPES.items()}
    data["touch"] = (torch.rand(*b, *MOTOR_SHAPES["touch"]) < 0.3).float()
    if obs == "visual":
        data["rgb"] = torch.randint(0, 256, (*b, 3, IMAGE, IMAGE), dtype=torch.uint8)
        data["depth"] = torch.rand(*b, 1, IMAGE, IMAGE)
        data["aff_map"] = (torch.rand(*b, 1, IMAGE, IMAGE) < 0.2).float()
    return TensorDict(data, batch_size=b)


def synthetic_rollout(actor, obs: str, envs: int = 2, steps: int = 16) -> TensorDict:
    """A collector-shaped batch [envs, steps]: observations, the actor's actions and log-probs, next step."""
    batch = random_obs((envs, steps), obs)
    with torch.no_grad():
        actor(batch)
    following = random_obs((envs, steps), obs)
    following["reward"] = torch.randn(envs, steps, 1)
    terminated = torch.zeros(envs, steps, 1, dtype=torch.bool)
    terminated[0, steps // 2] = True
    following["terminated"] = terminated
    following["done"] = terminated.clone()
    batch["next"] = following
    return batch

