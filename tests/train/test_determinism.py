"""The same seed trains the same run: with one collector process and with two, the first 10k frames give the
same metrics and the same weights bit for bit (tolerance 0; a collector process seeds its worlds and noise from
the run's seed and its index, and the batch gathers the processes in a fixed order), the two runs training at
the same time."""

from __future__ import annotations

import pytest
import torch

from dexvip.training.checkpoint import load_checkpoint
from tests.train.test_train import data_fields, records, train_at_once


@pytest.mark.slow
@pytest.mark.parametrize("workers", [1, 2])
def test_the_same_seed_gives_the_same_first_10k_frames(tmp_path, workers):
    runs = [tmp_path / "first", tmp_path / "second"]
    results = train_at_once(*([f"hydra.run.dir={run}", f"collector.workers={workers}", "collector.frames_per_batch=1000",
                               "collector.total_frames=10000", "checkpoint_interval=10000", "eval.after_training=false",
                               "seed=3"] for run in runs))
    for result in results:
        assert result.returncode == 0, result.stderr[-2000:]
    first, second = (records(run) for run in runs)
    assert [r["frames"] for r in first] == list(range(1000, 10001, 1000))
    assert [data_fields(r) for r in first] == [data_fields(r) for r in second]
    weights = [load_checkpoint(run / "checkpoints" / "last.pt")["loss"] for run in runs]
    assert all(torch.equal(weights[0][key], weights[1][key]) for key in weights[0])
    assert any(r["episode_reward"] != first[0]["episode_reward"] for r in first[1:]), "nothing was learned"
