"""The learner on ``device``, the collectors on the CPU: the collectors run a CPU copy of the learner's weights,
refreshed after each update, and checkpoints hold CPU tensors that load into a learner on any device. On a
machine without CUDA the plumbing is tested with the CPU as the learner's device; the CUDA tests skip."""

from __future__ import annotations

import collections
from pathlib import Path

import pytest
import torch

from dexvip.agents.models import collection_policy
from dexvip.training.checkpoint import load_checkpoint, on_cpu
from dexvip.training.loop import Trainer
from tests.conftest import compose_config
from tests.train.test_train import records, train

requires_cuda = pytest.mark.skipif(not torch.cuda.is_available(), reason="needs a CUDA device (none here)")
# Two batches of 400 frames.
SHORT = ("eval.after_training=false", "collector.frames_per_batch=400", "collector.total_frames=800")


def collector_policy_weights(collector) -> dict[str, torch.Tensor]:
    """The policy weights worker 0 runs: the in-process collector's, a collector process's, or a Ray actor's."""
    if hasattr(collector, "remote_collectors"):
        import ray

        return ray.get(collector.remote_collectors[0].state_dict.remote())["policy_state_dict"]
    state = collector.state_dict()
    return (state["worker0"] if "worker0" in state else state)["policy_state_dict"]


def pushed_weights(tmp_path: Path, *overrides: str) -> tuple[Trainer, list[dict], list[dict]]:
    """Train with ``overrides``; after each push, the weights worker 0 runs and the learner's (as the collection
    policy names them)."""
    trainer = Trainer(compose_config("experiment=smoke", *SHORT, *overrides), tmp_path)
    seen, learner = [], []
    push = Trainer._push_weights

    def recording_push(self, collector):
        push(self, collector)
        seen.append({k: v.clone() for k, v in collector_policy_weights(collector).items()})
        learner.append({k: v.detach().clone() for k, v in collection_policy(self.actor).state_dict().items()})

    trainer._push_weights = recording_push.__get__(trainer)
    try:
        trainer.train()
    finally:
        trainer.close()
    return trainer, seen, learner


@pytest.mark.slow
@pytest.mark.parametrize("workers", [1, 2])
def test_the_collectors_run_a_cpu_copy_of_the_learners_weights_after_each_update(tmp_path, workers):
    trainer, seen, learner = pushed_weights(tmp_path, f"collector.workers={workers}")
    # Before the first batch, and after each of the 2 updates.
    assert len(seen) == 3
    for worker, expected in zip(seen, learner):
        assert worker.keys() == expected.keys()
        assert all(value.device.type == "cpu" for value in worker.values())
        assert all(torch.equal(worker[key], expected[key].cpu()) for key in expected)
    assert not all(torch.equal(seen[0][key], seen[-1][key]) for key in seen[0]), "the updates changed no weight"
    # A copy of its own, not the learner's tensors (which on a GPU are not where the envs are).
    learner_storage = {p.data_ptr() for p in trainer.actor.parameters()}
    assert not learner_storage & {p.data_ptr() for p in trainer.collection_actor.parameters()}


def test_on_cpu_moves_every_tensor_and_keeps_the_state_dicts_structure():
    weights = collections.OrderedDict(weight=torch.ones(2), step=torch.tensor(3))
    weights._metadata = {"": {"version": 1}}
    state = {"loss": weights, "optimizer": {"state": {0: {"exp_avg": torch.zeros(2)}}, "param_groups": [{"lr": 1e-3}]},
             "rng": {"numpy": ("MT19937", 5, 0.0)}, "frames": 400}
    moved = on_cpu(state)
    assert type(moved["loss"]) is collections.OrderedDict and moved["loss"]._metadata == weights._metadata
    assert moved["loss"]["weight"] is weights["weight"]  # a CPU tensor stays as it is, uncopied
    assert moved["optimizer"]["state"][0]["exp_avg"].device.type == "cpu"
    assert moved["rng"] == state["rng"] and moved["frames"] == 400 and moved["optimizer"]["param_groups"] == [{"lr": 1e-3}]


def _tensors(value):
    if isinstance(value, torch.Tensor):
        yield value
    elif isinstance(value, dict):
        for item in value.values():
            yield from _tensors(item)
    elif isinstance(value, (list, tuple)):
        for item in value:
            yield from _tensors(item)


@pytest.mark.parametrize("device", ["cpu", pytest.param("cuda", marks=requires_cuda)])
def test_a_checkpoint_holds_cpu_tensors_and_resumes_a_learner_on_the_cpu(tmp_path, device):
    """Saved from a learner on ``device``, read without ``map_location`` (as on a CPU-only machine, where a CUDA
    tensor would not load), resumed by a learner on the CPU with the same weights and optimiser state."""
    overrides = ("experiment=smoke", "collector.normalize_observations=false")
    saved = Trainer(compose_config(*overrides, f"device={device}"), tmp_path)
    saved.frames = 200
    saved.save()
    saved.close()
    state = torch.load(tmp_path / "checkpoints" / "last.pt", weights_only=False)
    assert {tensor.device.type for tensor in _tensors(state)} == {"cpu"}
    resumed = Trainer(compose_config(*overrides, "device=cpu", "resume=true"), tmp_path)
    assert resumed.frames == 200
    for key, value in saved.loss.state_dict().items():
        assert torch.equal(resumed.loss.state_dict()[key], value.cpu()), key
    resumed.close()


@requires_cuda
def test_a_cpu_checkpoint_resumes_a_learner_on_cuda(tmp_path):
    overrides = ("experiment=smoke", "collector.normalize_observations=false")
    saved = Trainer(compose_config(*overrides), tmp_path)
    saved.save()
    saved.close()
    resumed = Trainer(compose_config(*overrides, "device=cuda", "resume=true"), tmp_path)
    assert {p.device.type for p in resumed.loss.parameters()} == {"cuda"}
    assert {p.device.type for p in resumed.collection_actor.parameters()} == {"cpu"}
    resumed.close()


@requires_cuda
@pytest.mark.slow
@pytest.mark.parametrize("workers", [1, 2])
def test_a_cuda_learner_trains_with_cpu_collectors_and_its_checkpoint_resumes_on_the_cpu(tmp_path, workers):
    run = (f"hydra.run.dir={tmp_path}", *SHORT, f"collector.workers={workers}")
    first = train(*run, "device=cuda")
    assert first.returncode == 0, first.stderr[-2000:]
    state = load_checkpoint(tmp_path / "checkpoints" / "last.pt")
    assert {tensor.device.type for tensor in _tensors(state)} == {"cpu"}
    resumed = train(*run, "collector.total_frames=1200", "device=cpu", "resume=true")
    assert resumed.returncode == 0, resumed.stderr[-2000:]
    assert [r["frames"] for r in records(tmp_path)] == [400, 800, 1200]
