"""``HeldVecNorm``: TorchRL's ``VecNormV2`` until its statistics hold, then held; the training env's setting."""

from __future__ import annotations

import pytest
import torch
from torchrl.envs import Compose, TransformedEnv, VecNormV2

from dexvip.envs.factory import NORMALIZED_KEYS, make_base_env, make_env, make_env_transforms
from dexvip.envs.normalization import HeldVecNorm
from tests.conftest import compose_config


def _normalised_rollout(transform, steps: int = 40):
    cfg = compose_config("experiment=smoke", "objects=quick")
    env = TransformedEnv(make_base_env(cfg, 3, seed=1), Compose(transform))
    actions = torch.rand(steps, 3, 30, generator=torch.Generator().manual_seed(3)) * 2 - 1
    td = env.reset()
    frames = [td.select(*NORMALIZED_KEYS).clone()]
    for action in actions:
        td["action"] = action
        td = env.step(td)["next"]
        frames.append(td.select(*NORMALIZED_KEYS).clone())
    return torch.stack(frames), env.transform.state_dict()


@pytest.mark.slow
def test_held_vecnorm_is_vecnormv2_while_it_updates():
    kwargs = dict(in_keys=list(NORMALIZED_KEYS), decay=0.9999, eps=1e-4, reduce_batch_dims=True)
    plain, plain_state = _normalised_rollout(VecNormV2(**kwargs))
    held, held_state = _normalised_rollout(HeldVecNorm(**kwargs, hold_after=(10**6, 3)))
    for key in NORMALIZED_KEYS:
        assert torch.equal(plain[key], held[key]), key
    for key, value in _statistics(plain_state).items():
        assert torch.equal(value, _statistics(held_state)[key]), key
    # The statistics moved: the comparison is not between two untouched states.
    assert not torch.equal(plain["joint_pos"][1], plain["joint_pos"][-1])


def _statistics(state: dict) -> dict:
    return state["transforms.0._extra_state"]


@pytest.mark.slow
def test_the_statistics_hold_after_the_configured_frames_and_a_resumed_env_keeps_them():
    kwargs = dict(in_keys=list(NORMALIZED_KEYS), decay=0.9999, eps=1e-4, reduce_batch_dims=True)
    # 3 worlds, one process: 3 frames a step; updated over the reset and 10 steps.
    held, held_state = _normalised_rollout(HeldVecNorm(**kwargs, hold_after=(30, 3)), steps=40)
    plain, plain_state = _normalised_rollout(HeldVecNorm(**kwargs), steps=40)
    first, first_state = _normalised_rollout(HeldVecNorm(**kwargs), steps=10)
    for key in _statistics(first_state):
        assert torch.equal(_statistics(held_state)[key], _statistics(first_state)[key]), key
        if not key.startswith("count"):
            assert not torch.equal(_statistics(plain_state)[key], _statistics(first_state)[key]), key
    for key in NORMALIZED_KEYS:
        assert torch.equal(held[key][:11], plain[key][:11]), key
        assert not torch.equal(held[key][11:], plain[key][11:]), key
    assert int(held_state["transforms.0.steps"]) == 40 and "transforms.0.steps" not in plain_state

    cfg = compose_config("experiment=smoke", "objects=quick")
    resumed = TransformedEnv(make_base_env(cfg, 3, seed=2), Compose(HeldVecNorm(**kwargs, hold_after=(30, 3))))
    resumed.transform.load_state_dict(held_state)
    resumed.rollout(5)
    state = resumed.transform.state_dict()
    assert int(state["transforms.0.steps"]) == 45
    for key in _statistics(held_state):
        assert torch.equal(_statistics(state)[key], _statistics(held_state)[key]), key


def test_a_training_env_holds_its_statistics_from_collector_normalize_observations_until():
    cfg = compose_config("experiment=smoke", "objects=quick", "collector.normalize_observations_until=400")
    training = make_env(cfg, 2, seed=0, normalize=True)
    (norm,) = [t for t in training.transform if isinstance(t, HeldVecNorm)]
    assert norm.hold_after == (400, 2 * cfg.collector.workers)
    evaluation = make_env_transforms(cfg, normalize=True)
    (norm,) = [t for t in evaluation if isinstance(t, HeldVecNorm)]
    assert norm.hold_after is None
