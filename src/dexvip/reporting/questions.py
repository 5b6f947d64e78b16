"""The paper's claims answered from the runs: Posture (does the prior make grasps more human-like?), Success
against GRAFF, the speed of learning (the paper: DexVIP reaches GRAFF's final success in 20% fewer frames), the
success kept under noise (the paper: 64% under heavy noise, 68% without) and Functionality of the affordance
methods against the controls."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from dexvip.evaluation.metrics import mean_std
from dexvip.reporting.comparisons import BASELINE, compare_groups, find_row, probability_text
from dexvip.reporting.formatting import fmt, frames_text, mean_std_text, seeds_text
from dexvip.reporting.runs import RunData, episode_value, evaluated

AFFORDANCE_METHODS = ("dexvip", "graff")  # rewarded for touching the affordance region
CONTROLS = ("com", "noprior")  # no affordance reward: what the affordance methods' Functionality is held against
LEARNING_WINDOW = 100_000  # frames over which the speed-of-learning answer averages the training success


def _missing(groups: dict[str, list[RunData]], *names: str) -> str | None:
    """``no graff runs`` or ``graff not evaluated`` for the first of ``names`` that has no evaluated runs; None
    if all have."""
    for name in names:
        if name not in groups:
            return f"no {name} runs"
        if not evaluated(groups[name]):
            return f"{name} not evaluated"
    return None


def _unavailable(groups: dict[str, list[RunData]], *names: str) -> str | None:
    """``n/a (no graff runs)``: ``_missing`` as a table cell or an answer."""
    missing = _missing(groups, *names)
    return None if missing is None else f"n/a ({missing})"


def _no_comparison(groups: dict[str, list[RunData]], reference: str, other: str) -> str:
    """Why ``comparison_rows`` holds no comparison of ``reference`` with ``other``."""
    return _unavailable(groups, reference, other) or f"n/a ({other} not evaluated under the noise of {reference})"


def _episodes_without_grasp(groups: dict[str, list[RunData]], name: str) -> int | None:
    """The number of evaluation episodes of ``name`` if none of them is a successful grasp; None if one is (or
    the group has none)."""
    with_eval = evaluated(groups.get(name, []))
    if not with_eval or any(int(r.results["overall"]["successes"]) for r in with_eval):
        return None
    return sum(int(r.results["overall"]["episodes"]) for r in with_eval)


def _no_grasp(groups: dict[str, list[RunData]], *names: str) -> str | None:
    """``graff (120 episodes) made no successful grasp in evaluation`` for those of ``names`` that made none."""
    counts = {name: n for name in names if (n := _episodes_without_grasp(groups, name)) is not None}
    if not counts:
        return None
    return " and ".join(f"{name} ({n} episodes)" for name, n in counts.items()) + " made no successful grasp in evaluation"


def _verdict(row: dict | None, higher: str = "yes") -> str | None:
    """From the interval of the mean paired difference: ``higher`` above 0, ``no`` below it, ``not shown`` when it
    holds 0; None without pairs."""
    if row is None or not row["pairs"]:
        return None
    if row["ci_low"] > 0:
        return higher
    if row["ci_high"] < 0:
        return "no, lower"
    return "not shown (the interval holds 0)"


def _at_least(row: dict) -> str:
    """``_verdict`` for "at least as high": an interval holding 0 is a yes."""
    verdict = _verdict(row, "yes, higher") or "cannot be told (no seed pair with an episode both ran)"
    return "yes, as high (the interval of the paired difference holds 0)" if verdict.startswith("not shown") else verdict


def _answer(question: str, parts: Sequence[str]) -> str:
    return f". **Answer** ({question}): " + "; ".join(parts) + "."


def _pair_verdict(groups: dict[str, list[RunData]], row: dict | None, first: str, other: str) -> str:
    """The verdict of ``first`` against ``other``, or why there is none (a group without grasps, or without
    runs)."""
    verdict = _verdict(row)
    if verdict is not None:
        return f"against {other}: {verdict}"
    reason = _missing(groups, first, other) or _no_grasp(groups, first, other) or "no episode both grasped"
    return f"against {other}: cannot be told ({reason})"


def _seed_mean_text(runs: Sequence[RunData], metric: str) -> str:
    """Mean ± std over the evaluated seeds of ``metric`` (%), with the seeds."""
    with_eval = evaluated(runs)
    return f"{mean_std_text([r.results['overall'][metric] for r in with_eval])} ({seeds_text(len(with_eval))})"


def posture_answer(groups: dict[str, list[RunData]], rows: Sequence[dict], reference: str) -> str:
    """P(improvement) and mean paired Posture difference (with its interval) of ``reference`` over graff and
    noprior: does the hand-pose prior make the grasps more human-like?"""
    parts = []
    for other in (BASELINE, "noprior"):
        row = find_row(rows, other, "posture")
        parts.append(f"{reference} vs {other}: " + (_no_comparison(groups, reference, other) if row is None else
                                        f"P(improvement) {probability_text(row)}, mean paired difference "
                                        f"{fmt(row['difference'])} [{fmt(row['ci_low'])}, {fmt(row['ci_high'])}] "
                                        f"({row['pairs']} pairs, {seeds_text(row['seeds'])})"))
    verdicts = [_pair_verdict(groups, find_row(rows, other, "posture"), reference, other)
                for other in (BASELINE, "noprior")]
    return "**Posture**: " + "; ".join(parts) + _answer(
        f"is {reference}'s Posture higher than {BASELINE}'s and noprior's? Posture is measured on successful grasps",
        verdicts)


def success_answer(groups: dict[str, list[RunData]], rows: Sequence[dict], reference: str) -> str:
    """Mean success (± std over seeds) of ``reference`` and graff, and the paired P(improvement)."""
    row = find_row(rows, BASELINE, "success")
    if row is None:
        return f"**Success** of {reference} vs {BASELINE}: {_no_comparison(groups, reference, BASELINE)}"
    return (f"**Success** (mean ± std over seeds): {reference} {_seed_mean_text(groups[reference], 'success')} vs "
            f"{BASELINE} {_seed_mean_text(groups[BASELINE], 'success')}; paired P(improvement) {probability_text(row)} "
            f"({row['pairs']} pairs, {seeds_text(row['seeds'])})" +
            _answer(f"is {reference}'s Success at least {BASELINE}'s?", [_at_least(row)]))


def window_means(metrics: Sequence[dict], window: int) -> dict[int, float]:
    """Mean training success (%) of the records of each window of frames, by the window's end: a record at ``f``
    frames falls in the window (end − window, end]. Records without a success rate are left out."""
    values: dict[int, list[float]] = {}
    for record in metrics:
        if record.get("success_rate") is not None:
            end = -(-int(record["frames"]) // window) * window
            values.setdefault(end, []).append(100.0 * record["success_rate"])
    return {end: float(np.mean(v)) for end, v in values.items()}


def learning_curve(runs: Sequence[RunData], window: int) -> list[tuple[int, float]]:
    """(window end in frames, mean over seeds of the window's training success in %) for the windows every run
    with metrics reached, in order; empty without metrics."""
    per_seed = [window_means(r.metrics, window) for r in runs if r.metrics]
    if not per_seed:
        return []
    ends = sorted(set.intersection(*(set(means) for means in per_seed)))
    return [(end, float(np.mean([means[end] for means in per_seed]))) for end in ends]


def frames_to_reach(curve: Sequence[tuple[int, float]], level: float) -> int | None:
    """The end of the first window of ``curve`` at or above ``level``; None if none is."""
    return next((end for end, value in curve if value >= level), None)


def speed_answer(groups: dict[str, list[RunData]], reference: str, window: int = LEARNING_WINDOW) -> str:
    """Frames ``reference`` and graff take to reach graff's final training success (its last window), and their
    ratio: the paper has DexVIP learn 20% faster than GRAFF (a ratio of 0.8)."""
    title = f"**Speed of learning** (training success, mean over seeds per {frames_text(window)}-frame window)"
    curves = {}
    for name in (reference, BASELINE):
        if name not in groups:
            return f"{title}: n/a (no {name} runs)"
        curves[name] = learning_curve(groups[name], window)
        if not curves[name]:
            return f"{title}: n/a (no {name} run has metrics.jsonl)"
    level_end, level = curves[BASELINE][-1]
    question = f"does {reference} reach {BASELINE}'s final training success in fewer frames?"
    if level <= 0.0:
        return (f"{title}: n/a ({BASELINE}'s final training success, its window ending at {frames_text(level_end)}, is "
                f"0.0%: there is nothing to reach)" + _answer(question, [f"not tested: {BASELINE} did not learn"]))
    reached = {name: frames_to_reach(curve, level) for name, curve in curves.items()}
    seeds = {name: seeds_text(sum(1 for r in groups[name] if r.metrics)) for name in curves}
    text = f"{title}: {BASELINE}'s final {level:.1f}% (its window ending at {frames_text(level_end)}) is reached by " + \
        ", ".join(f"{name} ({seeds[name]}) at {frames_text(reached[name])} frames" if reached[name] is not None
                  else f"{name} ({seeds[name]}): not reached (by {frames_text(curves[name][-1][0])})" for name in curves)
    if (never := _no_grasp(groups, BASELINE)) is not None:
        verdict = f"not tested: {never}, so its final training success ({level:.1f}%) is no level of skill to reach"
    elif reached[reference] is None:
        verdict = f"no, {reference} did not reach it"
    else:
        verdict = "yes" if reached[reference] < reached[BASELINE] else "no"
    if reached[reference] is None:
        return f"{text}; ratio n/a" + _answer(question, [verdict])
    return (f"{text}; ratio {reached[reference] / reached[BASELINE]:.2f} ({reference}'s frames / {BASELINE}'s, "
            f"below 1: faster; the paper: 0.8)" + _answer(question, [verdict]))


def noisy_groups(groups: dict[str, list[RunData]], reference: str) -> list[str]:
    """The groups of ``reference``'s own reward under noise (one per noise and schedule): what the noise
    question holds against its noise-free runs."""
    return [name for name, runs in groups.items()
            if runs[0].method == reference and runs[0].variant_reward is None and runs[0].noise != "none"]


def noise_answer(groups: dict[str, list[RunData]], reference: str, confidence: float, resamples: int,
                 seed: int) -> str:
    """Success of ``reference`` under each noise it ran with against its noise-free runs: the ratio of the means
    over seeds and the paired P(improvement) of the noisy runs over the noise-free ones. Does the policy keep
    its success when sensing and actuation are noisy?"""
    title = "**Under noise** (success; the paper: 64% under heavy noise against 68% without)"
    noisy = noisy_groups(groups, reference)
    if not noisy:
        return f"{title}: n/a (no {reference} runs under noise)"
    if (missing := _unavailable(groups, reference, *noisy)) is not None:
        return f"{title}: {missing}"
    clean = groups[reference]
    clean_mean = mean_std([r.results["overall"]["success"] for r in evaluated(clean)])[0]
    parts, verdicts = [], []
    for name in noisy:
        noisy_mean = mean_std([r.results["overall"]["success"] for r in evaluated(groups[name])])[0]
        ratio = f"{noisy_mean / clean_mean:.2f}x" if clean_mean > 0 else "ratio n/a"
        row = compare_groups(groups[name], clean, "success", confidence, resamples, seed)
        parts.append(f"{name} {_seed_mean_text(groups[name], 'success')} against {reference} "
                     f"{_seed_mean_text(clean, 'success')}, {ratio}; paired P(improvement) of the noisy over the "
                     f"noise-free {probability_text(row)} ({row['pairs']} pairs, {seeds_text(row['seeds'])})")
        verdicts.append(f"{name}: {_at_least(row)}")
    return f"{title}: " + "; ".join(parts) + _answer(f"does {reference} keep its noise-free Success under noise?",
                                                     verdicts)


def grasp_distance_text(runs: Sequence[RunData]) -> str:
    """The median over the group's successful episodes of the hand points' mean distance to the affordance
    region at the last step (cm), what Functionality compares with its threshold, and the number of grasps."""
    distances = [float(row["hand_affordance_distance"]) for r in evaluated(runs) if r.episodes for row in r.episodes
                 if episode_value(row, "success") and row["hand_affordance_distance"] not in ("", None)]
    if not distances:
        return "– (no grasp)"
    return f"{100.0 * float(np.median(distances)):.1f} cm ({len(distances)} grasps)"


def functionality_comparisons(groups: dict[str, list[RunData]], confidence: float, resamples: int,
                              seed: int) -> dict[tuple[str, str], dict | None]:
    """The paired Functionality comparison of each affordance method with each control, keyed (method, control);
    None where either group has no evaluated runs."""
    return {(name, control): None if _missing(groups, name, control) else
            compare_groups(groups[name], groups[control], "functionality", confidence, resamples, seed)
            for name in AFFORDANCE_METHODS for control in CONTROLS}


def functionality_table(groups: dict[str, list[RunData]], comparisons: dict[tuple[str, str], dict | None]) -> list[str]:
    """Mean Functionality (± std over seeds) of the affordance methods and the controls, how far their grasps
    are from the affordance region, and the paired P(improvement) of each affordance method over each control
    (``functionality_comparisons``): does rewarding the affordance region make functional grasps?"""
    lines = ["| Functionality | mean ± std over seeds | hand–affordance distance of the grasps (median) | "
             + " | ".join(f"P(improvement) over {c}" for c in CONTROLS) + " |", "|" + "---|" * (3 + len(CONTROLS))]
    for name in AFFORDANCE_METHODS + CONTROLS:
        missing = _unavailable(groups, name)
        cells = [missing or _seed_mean_text(groups[name], "functionality"),
                 "" if missing else grasp_distance_text(groups[name])]
        for control in CONTROLS:
            if name not in AFFORDANCE_METHODS:
                cells.append("")
            elif (missing := _unavailable(groups, name, control)) is not None:
                cells.append(missing)
            else:
                row = comparisons[name, control]
                cells.append(f"{probability_text(row)} ({row['pairs']} pairs, {seeds_text(row['seeds'])})")
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    return lines


def functionality_answer(groups: dict[str, list[RunData]], comparisons: dict[tuple[str, str], dict | None]) -> str:
    """Whether each affordance method's Functionality is higher than each control's, on their paired grasps."""
    verdicts = [f"{name} {_pair_verdict(groups, row, name, control)}" for (name, control), row in comparisons.items()]
    controls = "'s and ".join(CONTROLS)
    question = (f"is the Functionality of {' and '.join(AFFORDANCE_METHODS)} higher than {controls}'s? "
                f"Functionality is measured on successful grasps")
    return _answer(question, verdicts).removeprefix(". ")


def _threshold_text(groups: dict[str, list[RunData]]) -> str:
    """`` (a grasp is functional with its hand points on average within 3 cm of the region)`` from the runs'
    evaluation protocol; empty without an evaluated run."""
    threshold = next((r.results["protocol"]["functionality_threshold"] for runs in groups.values()
                      for r in evaluated(runs)), None)
    return "" if threshold is None else (f" (a grasp is functional with its hand points on average within "
                                         f"{100.0 * threshold:g} cm of the region)")


def questions(groups: dict[str, list[RunData]], rows: Sequence[dict], reference: str, confidence: float,
              resamples: int, seed: int) -> list[str]:
    """The paper's claims answered from these runs: Posture, Success, speed of learning, success under noise,
    Functionality."""
    comparisons = functionality_comparisons(groups, confidence, resamples, seed)
    return [f"Paired comparisons over seeds: a pair is the two methods' runs of the same seed rank, each scored by "
            f"its mean over the episodes both ran (same object and yaw; Functionality and Posture: the episodes both "
            f"grasped); P(improvement): the share of seed pairs the first does better on (ties half); bootstrap "
            f"{confidence:.0%} intervals over seed pairs.", "",
            f"- {posture_answer(groups, rows, reference)}",
            f"- {success_answer(groups, rows, reference)}",
            f"- {speed_answer(groups, reference)}",
            f"- {noise_answer(groups, reference, confidence, resamples, seed)}",
            f"- **Functionality** of the affordance methods and the controls{_threshold_text(groups)}:", ""] + \
        functionality_table(groups, comparisons) + ["", functionality_answer(groups, comparisons)]
