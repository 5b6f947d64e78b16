"""``BatchVecNorm`` against TorchRL's ``VecNormV2``: the same statistics and observations, bit for bit."""

from __future__ import annotations

import pytest
import torch
from torchrl.envs import Compose, TransformedEnv, VecNormV2

from dexvip.envs.factory import NORMALIZED_KEYS, make_base_env
from dexvip.envs.normalization import BatchVecNorm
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


@pytest.mark.parametrize("decay", [0.9999, 0.9])
def test_batch_vecnorm_is_vecnormv2_to_the_bit(decay):
    kwargs = dict(in_keys=list(NORMALIZED_KEYS), decay=decay, eps=1e-4, reduce_batch_dims=True)
    plain, plain_state = _normalised_rollout(VecNormV2(**kwargs))
    fast, fast_state = _normalised_rollout(BatchVecNorm(**kwargs))
    for key in NORMALIZED_KEYS:
        assert torch.equal(plain[key], fast[key]), key
    assert plain_state.keys() == fast_state.keys()
    plain_stats, fast_stats = plain_state["transforms.0._extra_state"], fast_state["transforms.0._extra_state"]
    assert plain_stats.keys() == fast_stats.keys()
    for key in plain_stats:
        assert torch.equal(plain_stats[key], fast_stats[key]), key
    # The statistics moved: the comparison is not between two untouched states.
    assert not torch.equal(plain["joint_pos"][1], plain["joint_pos"][-1])


def test_batch_vecnorm_state_loads_into_vecnormv2():
    kwargs = dict(in_keys=list(NORMALIZED_KEYS), decay=0.9999, eps=1e-4, reduce_batch_dims=True)
    _, state = _normalised_rollout(BatchVecNorm(**kwargs), steps=5)
    cfg = compose_config("experiment=smoke", "objects=quick")
    env = TransformedEnv(make_base_env(cfg, 1, seed=0), Compose(VecNormV2(**kwargs)))
    env.transform.load_state_dict(state)
    assert torch.equal(env.transform[0]._loc["joint_pos"], state["transforms.0._extra_state"]["loc.-|-.joint_pos"])  # noqa: SLF001
