"""Paired comparisons of two groups, paired by seed: a seed's runs of the two methods are one pair, scored on the
episodes both ran (same object and yaw, so that they differ only by the method); the bootstrap interval of the
mean paired difference over seeds and the probability of improvement (the share of seed pairs the first method
wins). A training run, not an episode, is the unit of replication: pooled episodes would count one seed's luck
as many draws."""

from __future__ import annotations

import math
from collections.abc import Sequence

from dexvip.evaluation.metrics import METRICS, paired_difference
from dexvip.reporting.runs import RunData, episode_value, evaluated

BASELINE = "graff"  # the method the summary line and the questions compare the reference with


def _condition(row: dict) -> tuple[str, float]:
    """What an episode's outcome depends on besides the policy: the object and its yaw (degrees)."""
    return row["object"], round(float(row["yaw_deg"]), 3)


def paired_values(first: Sequence[RunData], second: Sequence[RunData], metric: str) -> tuple[list, list, int]:
    """Per seed pair (the runs of the same seed rank), each group's mean over the episodes both ran (same object
    and yaw) where both are defined; a pair with no such episode is left out. Also the number of seed pairs."""
    a_runs, b_runs = [r for r in evaluated(first) if r.episodes], [r for r in evaluated(second) if r.episodes]
    a_means, b_means = [], []
    for a, b in zip(a_runs, b_runs):
        b_rows = {_condition(row): row for row in b.episodes}
        pairs = [(episode_value(row, metric), episode_value(other, metric)) for row in a.episodes
                 if (other := b_rows.get(_condition(row))) is not None]
        pairs = [(va, vb) for va, vb in pairs if va is not None and vb is not None]
        if pairs:
            a_means.append(sum(va for va, _ in pairs) / len(pairs))
            b_means.append(sum(vb for _, vb in pairs) / len(pairs))
    return a_means, b_means, min(len(a_runs), len(b_runs))


def compare_groups(first: Sequence[RunData], second: Sequence[RunData], metric: str, confidence: float,
                   resamples: int, seed: int) -> dict:
    """``paired_difference`` of ``first`` − ``second`` on ``metric`` over their seed pairs (``pairs``: those with
    an episode both ran and scored), with the number of seed pairs behind it."""
    a_values, b_values, seeds = paired_values(first, second, metric)
    return {"metric": metric, "seeds": seeds, **paired_difference(a_values, b_values, confidence, resamples, seed)}


def comparison_rows(groups: dict[str, list[RunData]], reference: str, confidence: float, resamples: int,
                    seed: int) -> list[dict]:
    """Paired comparisons of ``reference`` with every other group evaluated under the same noise."""
    ref_runs = groups.get(reference, [])
    if not evaluated(ref_runs):
        return []
    noise = ref_runs[0].noise
    return [{"reference": reference, "other": name, **compare_groups(ref_runs, runs, metric, confidence, resamples, seed)}
            for name, runs in groups.items() if name != reference and evaluated(runs) and runs[0].noise == noise
            for metric in METRICS]


def find_row(rows: Sequence[dict], other: str, metric: str) -> dict | None:
    """The comparison with ``other`` on ``metric`` among ``comparison_rows``' rows, if made."""
    return next((row for row in rows if row["other"] == other and row["metric"] == metric), None)


def probability_text(row: dict | None) -> str:
    """A row's probability of improvement with two decimals; ``n/a`` without a row or without pairs."""
    value = math.nan if row is None else row["probability_of_improvement"]
    return f"{value:.2f}" if math.isfinite(value) else "n/a"


def headline(rows: Sequence[dict], reference: str, other: str = BASELINE) -> str:
    """``<reference>_vs_<other> posture=<p> success=<p>``: the probabilities of improvement of the paired
    comparison on Posture and Success, ``n/a`` where there is none (a group missing or not evaluated)."""
    return (f"{reference}_vs_{other} posture={probability_text(find_row(rows, other, 'posture'))} "
            f"success={probability_text(find_row(rows, other, 'success'))}")
