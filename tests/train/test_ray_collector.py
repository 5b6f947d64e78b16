"""``collector=ray``: the run's workers as Ray actors, on a local Ray of 2 workers started by the collector on this
machine. A run trains, checkpoints worker 0's normaliser statistics and resumes; it collects exactly what 2
collector processes collect; the actors run the learner's weights after each update; a missing Ray, a wrong
address or a cluster too small for the workers is one line."""

from __future__ import annotations

import re
import signal

import pytest
import torch

from dexvip.errors import UserError
from dexvip.training.checkpoint import load_checkpoint
from dexvip.training.loop import Trainer
from dexvip.training.ray_collection import RayError, ray_init_config, ray_installed
from tests.conftest import compose_config
from tests.train.test_learner_device import SHORT, pushed_weights
from tests.train.test_train import _interrupt_a_long_run, data_fields, records, train

requires_ray = pytest.mark.skipif(not ray_installed(), reason='needs Ray: pip install -e ".[cluster]"')
TWO_WORKERS = ("collector.workers=2", *SHORT)


@requires_ray
@pytest.mark.slow
def test_a_ray_run_collects_as_two_processes_do_checkpoints_worker_0s_statistics_and_resumes(tmp_path):
    processes, on_ray = tmp_path / "processes", tmp_path / "ray"
    for run_dir, backend in ((processes, ()), (on_ray, ("collector=ray",))):
        result = train(f"hydra.run.dir={run_dir}", *backend, *TWO_WORKERS)
        assert result.returncode == 0, result.stderr[-2000:]
    # The same env factories, seeds and weights: the same batches, bit for bit.
    assert [data_fields(r) for r in records(on_ray)] == [data_fields(r) for r in records(processes)]
    ray_state, processes_state = (load_checkpoint(d / "checkpoints" / "last.pt") for d in (on_ray, processes))
    for part in ("env_transform", "loss"):
        torch.testing.assert_close(ray_state[part], processes_state[part], rtol=0, atol=0)
    resumed = train(f"hydra.run.dir={on_ray}", "collector=ray", *TWO_WORKERS, "collector.total_frames=1200",
                    "resume=true")
    assert resumed.returncode == 0, resumed.stderr[-2000:]
    assert [r["frames"] for r in records(on_ray)] == [400, 800, 1200]


@requires_ray
@pytest.mark.slow
def test_sigterm_on_a_ray_run_writes_a_checkpoint_and_exits(tmp_path):
    """``ray.init`` sets a SIGTERM handler of its own, which would exit at once: training's replaces it."""
    returncode, stderr = _interrupt_a_long_run(tmp_path, signal.SIGTERM, "collector=ray", "collector.workers=2",
                                            "collector.frames_per_batch=400")
    assert returncode == 128 + signal.SIGTERM and "Traceback" not in stderr, stderr[-2000:]
    assert load_checkpoint(tmp_path / "checkpoints" / "last.pt")["frames"] == records(tmp_path)[-1]["frames"] > 0


@requires_ray
@pytest.mark.slow
def test_the_ray_actors_run_the_learners_weights_after_each_update(tmp_path):
    _, seen, learner = pushed_weights(tmp_path, "collector=ray", "collector.workers=2")
    assert len(seen) == 3
    for actor, expected in zip(seen, learner):
        assert all(value.device.type == "cpu" for value in actor.values())
        assert all(torch.equal(actor[key], expected[key]) for key in expected)
    assert not all(torch.equal(seen[0][key], seen[-1][key]) for key in seen[0])


def test_collector_ray_keeps_the_cpu_collectors_settings_and_adds_rays():
    cpu, on_ray = compose_config(), compose_config("collector=ray")
    for key in ("total_frames", "frames_per_batch", "workers", "worlds_per_worker", "physics_threads"):
        assert on_ray.collector[key] == cpu.collector[key], key
    assert on_ray.collector.backend.value == "ray" and cpu.collector.backend.value == "processes"
    assert (on_ray.collector.address, on_ray.collector.num_cpus, on_ray.collector.memory_gb) == (None, 1, None)


def test_collector_ray_without_ray_installed_is_one_line(tmp_path, monkeypatch):
    monkeypatch.setattr("dexvip.training.ray_collection.ray_installed", lambda: False)
    with pytest.raises(UserError, match=re.escape('collector.backend=ray: Ray is not installed here (pip install -e ".[cluster]")')):
        Trainer(compose_config("experiment=smoke", "collector=ray"), tmp_path)


@pytest.mark.parametrize(("override", "message"), [
    ("collector.num_cpus=0", "collector.num_cpus=0.0: must be > 0"),
    ("collector.memory_gb=-1", "collector.memory_gb=-1.0: must be null or > 0"),
])
def test_bad_ray_resources_are_one_line(tmp_path, override, message):
    with pytest.raises(UserError, match=re.escape(message)):
        Trainer(compose_config("experiment=smoke", "collector=ray", override), tmp_path)


@requires_ray
def test_an_address_where_no_cluster_answers_is_one_line():
    collector = compose_config("collector=ray", "collector.address=127.0.0.1:1").collector
    with pytest.raises(RayError, match=re.escape("collector.address=127.0.0.1:1: no Ray cluster answers there")):
        ray_init_config(collector)


@requires_ray
def test_a_cluster_with_fewer_cpus_than_the_workers_reserve_is_one_line():
    import ray

    collector = compose_config("collector=ray", "collector.workers=2", "collector.num_cpus=1").collector
    ray.init(address="local", num_cpus=1, include_dashboard=False)
    try:
        with pytest.raises(RayError, match=re.escape("collector.workers=2 x collector.num_cpus=1.0 needs 2 CPUs; the Ray cluster this process is connected to has 1")):
            ray_init_config(collector)
    finally:
        ray.shutdown()
