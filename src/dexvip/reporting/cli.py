"""The Hydra entry point of ``python -m dexvip.report`` on ``conf/report.yaml``: bad input ends with one line."""

from __future__ import annotations

from pathlib import Path

from omegaconf import OmegaConf

from dexvip.errors import UserError
from dexvip.reporting.build import ReportConfig, build_report

SCHEMAS = {"report_schema": ReportConfig}


def run(rcfg) -> Path:
    rcfg = OmegaConf.to_object(rcfg)
    try:
        out = build_report(rcfg)
    except UserError as error:
        raise SystemExit(f"report: {error}") from None
    figures = sorted(p.name for p in out.glob("*.png"))
    print(f"report: {out / 'README.md'} ({len(figures)} figures: {', '.join(figures)})")
    return out


def register_config() -> None:
    """Register the schema ``conf/report.yaml`` extends."""
    from dexvip.cli import register_schemas

    register_schemas(SCHEMAS)


def main() -> None:
    from dexvip.cli import run_hydra

    run_hydra("report", run, SCHEMAS)
