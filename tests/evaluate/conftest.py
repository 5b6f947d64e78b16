"""One real smoke training run shared by the evaluation and report tests (a few seconds, in process)."""

from __future__ import annotations

import contextlib
import io

import pytest

from tests.conftest import compose_config


@pytest.fixture(scope="session")
def trained(tmp_path_factory):
    """A Trainer after ``experiment=smoke method=graff`` (one object, 400 frames), its env still open."""
    from dexvip.training.loop import Trainer

    run_dir = tmp_path_factory.mktemp("smoke_run")
    trainer = Trainer(compose_config("experiment=smoke", "method=graff", "eval.after_training=false"), run_dir)
    trainer.train()
    yield trainer
    trainer.close()


@pytest.fixture(scope="session")
def evaluated(trained):
    """``evaluate_trainer(trained, 2)``: its returned summary and what it printed."""
    from dexvip.evaluation.runs import evaluate_trainer

    printed = io.StringIO()
    with contextlib.redirect_stdout(printed):
        summary = evaluate_trainer(trained, 2)
    return summary, printed.getvalue()
