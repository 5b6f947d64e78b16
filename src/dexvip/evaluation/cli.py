"""The Hydra entry point of ``python -m dexvip.evaluate`` on ``conf/evaluate.yaml``: evaluates one checkpoint or
a sweep, prints the one-line summary last, and ends bad input (a missing file, an unknown object, a bad setting)
with one line instead of a traceback.
"""

from __future__ import annotations

from omegaconf import DictConfig, OmegaConf

from dexvip.errors import UserError
from dexvip.evaluation.config import SCHEMAS
from dexvip.evaluation.protocol import EvaluationError
from dexvip.evaluation.runs import evaluate_checkpoint, evaluate_sweep
from dexvip.evaluation.tables import summary_line
from dexvip.validation import check_evaluate_config


def run(ecfg: DictConfig) -> dict:
    """The entry point's body: one checkpoint or a sweep; bad input exits with one line."""
    ecfg = OmegaConf.to_object(ecfg)
    try:
        check_evaluate_config(ecfg)
        if (ecfg.checkpoint is None) == (ecfg.sweep is None):
            raise EvaluationError("give exactly one of checkpoint=<run>/checkpoints/last.pt or sweep=<dir>")
        if ecfg.sweep is not None:
            if ecfg.out_dir is not None:
                raise EvaluationError("out_dir is for one checkpoint: a sweep's runs write to their own <run>/eval")
            overall = evaluate_sweep(ecfg)
        else:
            overall = evaluate_checkpoint(ecfg, ecfg.checkpoint, ecfg.out_dir).overall
    except UserError as error:
        raise SystemExit(f"evaluate: {error}") from None
    print(summary_line(overall))
    return overall


def main() -> None:
    from dexvip.cli import run_hydra

    run_hydra("evaluate", run, SCHEMAS)
