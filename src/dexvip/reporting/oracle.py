"""The scripted oracle's evaluation beside the report: the reference for Functionality and Posture."""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

from dexvip.evaluation.metrics import METRICS
from dexvip.reporting.formatting import METRIC_TITLES, fmt
from dexvip.reporting.runs import ReportError, RunData, evaluated, read_json

ORACLE_BESIDE = Path("oracle") / "results.json"


def load_oracle(path: str | os.PathLike) -> dict:
    """An oracle evaluation's ``results.json`` (``write_evaluation``'s format)."""
    file = Path(path)
    if not file.is_file():
        raise ReportError(f"oracle_results: no such file {file}")
    oracle = read_json(file)
    if not isinstance(oracle, dict) or not {"overall", "per_object"} <= oracle.keys():
        raise ReportError(f"oracle_results: {file} is not an evaluation's results.json (no overall and per_object)")
    return oracle


def oracle_table(oracle: dict, objects: Sequence[str]) -> list[str]:
    """The oracle's metrics per object, those of ``objects`` it evaluated first, then its overall row."""
    per_object = oracle["per_object"]
    order = [name for name in objects if name in per_object]
    order += [name for name in per_object if name not in order]
    lines = ["| object | episodes | " + " | ".join(METRIC_TITLES[m] for m in METRICS) + " |",
             "|" + "---|" * (2 + len(METRICS))]
    for name, stats in [(name, per_object[name]) for name in order] + [("overall", oracle["overall"])]:
        lines.append(f"| {name} | {stats['episodes']} | " + " | ".join(fmt(stats.get(m)) for m in METRICS) + " |")
    return lines


def oracle_section(path: str, oracle: dict, runs: Sequence[RunData]) -> list[str]:
    objects = list(dict.fromkeys(obj for r in evaluated(runs) for obj in r.results["per_object"]))
    shared = sum(name in oracle["per_object"] for name in objects)
    first = (f"first the objects of this report's runs ({shared} of their {len(objects)})" if shared
             else "none of them an object of this report's runs")
    return [f"`{path}`: the scripted oracle evaluated as a policy (`python -m dexvip.evaluation.oracle`). It grasps at "
            f"the affordance region by construction: its Functionality and Posture (over its successful grasps) are "
            f"what this project's thresholds give such grasps. Per object, {first}:", ""] + oracle_table(oracle, objects)
