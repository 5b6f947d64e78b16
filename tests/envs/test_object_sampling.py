"""Which object each training episode gets: ``object_sampling=uniform`` (the task's own draw) or ``balanced``."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from tensordict import TensorDict

from dexvip.envs.factory import make_base_env, make_env
from dexvip.envs.object_sampling import FailureWeightedObjects, ObjectSamplingConfigError, make_object_sampler
from tests.conftest import compose_config

QUICK = ("experiment=smoke", "objects=quick")


def _episode_end(sampler, grasped_steps: list[int], objects: list[int], length: int = 5) -> None:
    """One episode of ``length`` steps per world, world ``i`` on object ``objects[i]`` and grasping during its
    last ``grasped_steps[i]`` steps."""
    n = len(objects)
    for t in range(length):
        grasped = torch.tensor([t >= length - g for g in grasped_steps]).reshape(n, 1)
        done = torch.full((n, 1), t == length - 1)
        sampler._step(None, TensorDict(grasped=grasped, done=done, object_index=torch.tensor(objects).reshape(n, 1),
                                       batch_size=[n]))


def test_each_object_is_weighted_by_its_own_recent_failures():
    sampler = FailureWeightedObjects(n_objects=3, episodes=4, smoothing=0.5, window=3)
    assert sampler.weights == pytest.approx([1 / 3] * 3)
    # World 0 holds object 1 for its last 3 steps (a success), worlds 1 and 2 object 2 for only 2 (failures).
    _episode_end(sampler, grasped_steps=[3, 2, 2], objects=[1, 2, 2])
    assert sampler.success_rate.tolist() == pytest.approx([0.0, 0.25, 0.0])
    for _ in range(20):
        _episode_end(sampler, grasped_steps=[5, 5, 0], objects=[1, 2, 0])
    # Objects 1 and 2 grasped every time now, object 0 never: weights 1.5 : ~0.5 : ~0.5.
    rates = sampler.success_rate.numpy()
    assert rates[0] == 0.0 and rates[1:] == pytest.approx([1.0, 1.0], abs=0.01)
    expected = (1.0 - rates + 0.5) / (1.0 - rates + 0.5).sum()
    assert sampler.weights == pytest.approx(expected) and sampler.weights[0] > 0.59
    resumed = FailureWeightedObjects(n_objects=3, episodes=4, smoothing=0.5, window=3)
    resumed.load_state_dict(sampler.state_dict())
    assert resumed.weights == pytest.approx(sampler.weights)


@pytest.mark.slow
def test_set_weights_draw_the_objects_and_no_weights_draw_what_the_task_always_drew():
    cfg = compose_config(*QUICK)
    plain, unset, weighted = (make_base_env(cfg, worlds=3, seed=7) for _ in range(3))
    unset.set_object_weights(None)
    weighted.set_object_weights(np.array([0.0, 1.0, 0.0]))
    drawn = {name: [] for name in ("plain", "unset", "weighted")}
    for _ in range(4):
        for name, env in (("plain", plain), ("unset", unset), ("weighted", weighted)):
            drawn[name] += env.reset()["object_index"].reshape(-1).tolist()
    assert drawn["unset"] == drawn["plain"] and len(set(drawn["plain"])) > 1
    assert drawn["weighted"] == [1] * 12
    with pytest.raises(ValueError, match="3 probabilities"):
        weighted.set_object_weights(np.array([0.5, 0.5]))
    for env in (plain, unset, weighted):
        env.close()


@pytest.mark.slow
def test_a_balanced_training_env_draws_the_failed_object_more_often_and_evaluation_is_unchanged():
    cfg = compose_config(*QUICK, "object_sampling=balanced", "object_sampling.smoothing=0.01")
    env = make_env(cfg, worlds=3, seed=0, normalize=False)
    (sampler,) = [t for t in env.transform if isinstance(t, FailureWeightedObjects)]
    sampler.success_rate.copy_(torch.tensor([1.0, 0.0, 1.0], dtype=torch.float64))  # only object 1 is failed
    drawn = []
    for _ in range(10):
        drawn += env.reset()["object_index"].reshape(-1).tolist()
    # Weights 0.01 : 1.01 : 0.01.
    assert drawn.count(1) >= 27
    env.close()
    uniform = make_env(compose_config(*QUICK), worlds=3, seed=0, normalize=False)
    assert not any(isinstance(t, FailureWeightedObjects) for t in uniform.transform)
    uniform.close()


def test_bad_sampling_settings_name_their_key():
    with pytest.raises(ObjectSamplingConfigError, match="object_sampling.smoothing must be > 0"):
        FailureWeightedObjects(3, episodes=10, smoothing=0.0, window=3)
    with pytest.raises(ObjectSamplingConfigError, match="object_sampling.name: unknown 'often'"):
        make_object_sampler(compose_config(*QUICK, "object_sampling=balanced", "object_sampling.name=often").object_sampling,
                            3, 10)
