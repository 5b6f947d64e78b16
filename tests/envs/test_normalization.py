"""``BatchVecNorm`` against TorchRL's ``VecNormV2``: the same statistics and observations, bit for bit."""

from __future__ import annotations

import pytest
import torch
from tensordict import TensorDict
from torchrl.envs import Compose, TransformedEnv, VecNormV2

from dexvip.envs.factory import NORMALIZED_KEYS, make_base_env, make_env, make_env_transforms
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
@pytest.mark.slow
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


def _statistics(state: dict) -> dict:
    return state["transforms.0._extra_state"]


@pytest.mark.slow
def test_the_statistics_hold_after_the_configured_frames_and_a_resumed_env_keeps_them():
    kwargs = dict(in_keys=list(NORMALIZED_KEYS), decay=0.9999, eps=1e-4, reduce_batch_dims=True)
    # 3 worlds, one process: 3 frames a step; updated over the reset and 10 steps.
    held, held_state = _normalised_rollout(BatchVecNorm(**kwargs, hold_after=(30, 3)), steps=40)
    plain, plain_state = _normalised_rollout(BatchVecNorm(**kwargs), steps=40)
    first, first_state = _normalised_rollout(BatchVecNorm(**kwargs), steps=10)
    for key in _statistics(first_state):
        assert torch.equal(_statistics(held_state)[key], _statistics(first_state)[key]), key
        if not key.startswith("count"):
            assert not torch.equal(_statistics(plain_state)[key], _statistics(first_state)[key]), key
    for key in NORMALIZED_KEYS:
        assert torch.equal(held[key][:11], plain[key][:11]), key
        assert not torch.equal(held[key][11:], plain[key][11:]), key
    assert int(held_state["transforms.0.steps"]) == 40 and "transforms.0.steps" not in plain_state

    cfg = compose_config("experiment=smoke", "objects=quick")
    resumed = TransformedEnv(make_base_env(cfg, 3, seed=2), Compose(BatchVecNorm(**kwargs, hold_after=(30, 3))))
    resumed.transform.load_state_dict(held_state)
    resumed.rollout(5)
    state = resumed.transform.state_dict()
    assert int(state["transforms.0.steps"]) == 45
    for key in _statistics(held_state):
        assert torch.equal(_statistics(state)[key], _statistics(held_state)[key]), key


def test_a_training_env_holds_its_statistics_from_collector_normalize_observations_until():
    cfg = compose_config("experiment=smoke", "objects=quick", "collector.normalize_observations_until=400")
    training = make_env(cfg, 2, seed=0, normalize=True)
    (norm,) = [t for t in training.transform if isinstance(t, BatchVecNorm)]
    assert norm.hold_after == (400, 2 * cfg.collector.workers)
    evaluation = make_env_transforms(cfg, normalize=True)
    (norm,) = [t for t in evaluation if isinstance(t, BatchVecNorm)]
    assert norm.hold_after is None


def _quickstart_rollout(plain: bool) -> tuple[list, dict, BatchVecNorm | VecNormV2]:
    """The quickstart's own training env (its keys with the critic's noise-free copies, the 10 worlds of one of
    its collector processes) over steps, a reset and a state load, normalised by ``BatchVecNorm`` or,
    ``plain``, by ``VecNormV2`` in its place."""
    cfg = compose_config(
        "experiment=quickstart", "noise=heavy", "noise_schedule=full", "collector.normalize_observations_until=null"
    )
    env = make_env(cfg, 10, seed=5, normalize=True)
    index, norm = next((i, t) for i, t in enumerate(env.transform) if isinstance(t, BatchVecNorm))
    assert any(key.startswith("true_") for key in norm.in_keys)
    if plain:
        env.transform.pop(index)
        norm = VecNormV2(in_keys=list(norm.in_keys), decay=norm.decay, eps=norm.eps, reduce_batch_dims=True)
        env.transform.insert(index, norm)
    keys = list(norm.in_keys)
    actions = torch.rand(40, 10, 30, generator=torch.Generator().manual_seed(4)) * 2 - 1
    frames, saved = [], None
    td = env.reset()
    for t, action in enumerate(actions):
        if t == 25:
            td = env.reset()
        if t == 30:
            saved = {k: v.clone() if isinstance(v, torch.Tensor) else {n: x.clone() for n, x in v.items()}
                     for k, v in env.transform.state_dict().items()}
        if t == 35:
            env.transform.load_state_dict(saved)
        frames.append(td.select(*keys).clone())
        td["action"] = action
        td = env.step(td)["next"]
    frames.append(td.select(*keys).clone())
    state = env.transform.state_dict()
    env.close()
    return frames, state, norm


@pytest.mark.slow
def test_the_packed_statistics_of_the_quickstarts_env_are_vecnormv2s_to_the_bit():
    plain, plain_state, _ = _quickstart_rollout(plain=True)
    packed, packed_state, norm = _quickstart_rollout(plain=False)
    assert norm._packed is not None  # noqa: SLF001 - the packed path ran
    for a, b in zip(plain, packed, strict=True):
        for key in a.keys():
            assert torch.equal(a[key], b[key]), key
    assert plain_state.keys() == packed_state.keys()
    for name, value in plain_state.items():
        if isinstance(value, dict):
            assert value.keys() == packed_state[name].keys()
            for key in value:
                assert torch.equal(value[key], packed_state[name][key]), key
        else:
            assert torch.equal(value, packed_state[name]), name
    assert not torch.equal(plain[2]["true_hand_aff_dist"], plain[-1]["true_hand_aff_dist"])


@pytest.mark.parametrize("worlds", [1, 3, 10, 20, 64])
def test_the_packed_statistics_equal_vecnormv2s_for_any_batch(worlds):
    # Torch's sums over the batch depend on the tensor's width beyond a few rows: a packed [worlds, all keys]
    # reduction would differ from each key's in the last bit.
    shapes = {"joint_pos": (30,), "hand_aff_dist": (200,), "aff_points": (200, 3), "true_joint_pos": (30,)}
    generator = torch.Generator().manual_seed(worlds)

    def batch():
        return TensorDict({k: torch.randn(worlds, *shape, generator=generator) * 3 + 1 for k, shape in shapes.items()},
                          batch_size=[worlds])

    kwargs = dict(in_keys=list(shapes), decay=0.99, eps=1e-4, reduce_batch_dims=True)
    plain, packed = VecNormV2(**kwargs), BatchVecNorm(**kwargs)
    for step in range(12):
        data = batch()
        if step in (0, 7):  # a reset: VecNormV2's own code, on the packed views after the first
            a, b = plain._reset(data.clone(), data.clone()), packed._reset(data.clone(), data.clone())  # noqa: SLF001
        else:
            a, b = plain._step(data.clone(), data.clone()), packed._step(data.clone(), data.clone())  # noqa: SLF001
        for key in shapes:
            assert torch.equal(a[key], b[key]), (step, key)
    assert packed._packed is not None  # noqa: SLF001
    plain_state, packed_state = plain.state_dict(), packed.state_dict()
    for name, value in plain_state["_extra_state"].items():
        assert torch.equal(value, packed_state["_extra_state"][name]), name
