"""The smoke preset at seed 0 trains and evaluates to the metrics recorded in ``fixtures/smoke_seed0_metrics.json``,
exactly (tolerance 0: one collector process reseeded from (seed, iteration) at every batch, and JSON keeps each
float's every digit): a change meant to leave training alone must leave these numbers alone.

The fixture holds each iteration's record of ``metrics.jsonl`` without the wall-clock fields, and the summary's
evaluation without its speed and folder. After a change that is meant to alter training, the test's failure
names the file of the new numbers to put in its place."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from tests.train.test_train import TIMING, data_fields, records, train

FIXTURE = Path(__file__).parent / "fixtures" / "smoke_seed0_metrics.json"
# Fields of the evaluation that depend on the machine or the run's folder, not on the data.
EVALUATION_CONTEXT = {"episodes_per_second", "out_dir"}


def smoke_metrics(run_dir: Path) -> dict:
    """A finished run's deterministic metrics, in the fixture's layout."""
    evaluation = json.loads((run_dir / "summary.json").read_text())["evaluation"]
    return {
        "training": [data_fields(record) for record in records(run_dir)],
        "evaluation": {k: v for k, v in evaluation.items() if k not in EVALUATION_CONTEXT},
    }


def test_the_fixture_holds_no_timing_fields():
    recorded = json.loads(FIXTURE.read_text())
    assert [r["frames"] for r in recorded["training"]] == [200, 400]
    assert not any(TIMING & set(r) for r in recorded["training"])
    assert not EVALUATION_CONTEXT & set(recorded["evaluation"]) and recorded["evaluation"]["episodes"] == 1


@pytest.mark.slow
def test_the_smoke_run_at_seed_0_gives_the_recorded_metrics(tmp_path):
    run_dir = tmp_path / "run"
    result = train(f"hydra.run.dir={run_dir}", "seed=0")
    assert result.returncode == 0, result.stderr[-2000:]
    observed = smoke_metrics(run_dir)
    observed_path = tmp_path / FIXTURE.name
    observed_path.write_text(json.dumps(observed, indent=1))
    assert observed == json.loads(FIXTURE.read_text()), f"this code's metrics: {observed_path}"
