"""The report's Markdown tables: the summary over seeds, intervals over seeds, per object, paired comparisons and
the robustness grid."""

from __future__ import annotations

from collections.abc import Sequence

from dexvip.evaluation.metrics import METRICS
from dexvip.reporting.formatting import METRIC_TITLES, fmt, mean_std_text, seeds_text
from dexvip.reporting.runs import RunData, episode_values, evaluated, group_summary
from dexvip.reporting.statistics import hierarchical_bootstrap, iqm_over_seeds


def summary_table(groups: dict[str, list[RunData]], last_line: str) -> list[str]:
    """Mean ± std over seeds per evaluated group, then ``last_line`` right under the rows: the table's last line
    (GitHub shows it as a last row), which scripts read as the report's headline."""
    header = ("| method | seeds | episodes | " + " | ".join(METRIC_TITLES[m] for m in METRICS)
              + " | lift | episode reward |")
    lines = [header, "|" + "---|" * (5 + len(METRICS))]
    for name, runs in groups.items():
        summary = group_summary(runs)
        if not summary["seeds"]:
            continue
        stats = summary["metrics"]
        cells = [mean_std_text([r.results["overall"][m] for r in evaluated(runs)]) for m in METRICS]
        lines.append(f"| {name} | {summary['seeds']} | {summary['episodes']} | " + " | ".join(cells)
                     + f" | {fmt(stats['lift_rate']['mean'])} | {fmt(stats['episode_reward']['mean'], 2)} |")
    return lines + [last_line]


def interval_table(groups: dict[str, list[RunData]], confidence: float, resamples: int, seed: int) -> list[str]:
    """Per evaluated group and metric: the mean over seeds with its hierarchical-bootstrap interval (seeds, then
    episodes within a seed), the interquartile mean of the per-seed values with rliable's interval over seeds,
    and the per-seed values themselves."""
    lines = [f"{confidence:.0%} intervals that respect seeds ({resamples} resamples): the mean over seeds with a "
             f"hierarchical bootstrap (seeds, then episodes within each), the interquartile mean (IQM) over seeds "
             f"with rliable's interval, and each seed's value.", "",
             "| method | metric | mean [CI] | IQM [CI] | per seed | seeds | episodes |", "|---|---|---|---|---|---|---|"]
    for name, runs in groups.items():
        with_episodes = [r for r in evaluated(runs) if r.episodes]
        if not with_episodes:
            continue
        for metric in METRICS:
            per_seed = [episode_values([r], metric) for r in with_episodes]
            mean = hierarchical_bootstrap(per_seed, confidence, resamples, seed)
            if not mean["seeds"]:
                continue
            seed_values = [sum(v) / len(v) for v in per_seed if v]
            iqm = iqm_over_seeds(seed_values, confidence, resamples, seed)
            lines.append(f"| {name} | {METRIC_TITLES[metric]} | {mean['mean']:.1f} [{mean['ci_low']:.1f}, "
                         f"{mean['ci_high']:.1f}] | {iqm['iqm']:.1f} [{iqm['ci_low']:.1f}, {iqm['ci_high']:.1f}] | "
                         + ", ".join(f"{v:.1f}" for v in seed_values) + f" | {mean['seeds']} | {mean['episodes']} |")
    return lines


def unseen_groups(groups: dict[str, list[RunData]]) -> dict[str, list[RunData]]:
    """For each group evaluated on objects it never trained on (``<run>/eval-<set>``): the group on its training
    objects, then one pseudo-group per such set holding those evaluations, its seeds the runs that have one."""
    paired: dict[str, list[RunData]] = {}
    for name, runs in groups.items():
        sets = list(dict.fromkeys(s for r in runs for s in r.unseen))
        if not sets:
            continue
        paired[f"{name}: trained objects"] = runs
        for held_out in sets:
            paired[f"{name}: {held_out} (never trained on)"] = [r.unseen[held_out] for r in runs if held_out in r.unseen]
    return paired


def per_object_table(name: str, runs: Sequence[RunData]) -> list[str]:
    with_eval = evaluated(runs)
    objects = list(dict.fromkeys(obj for r in with_eval for obj in r.results["per_object"]))
    lines = [f"**{name}** ({seeds_text(len(with_eval))}; mean ± std over seeds)", "",
             "| object | episodes (all seeds) | " + " | ".join(METRIC_TITLES[m] for m in METRICS) + " |",
             "|" + "---|" * (2 + len(METRICS))]
    for obj in objects:
        per_seed = [r.results["per_object"][obj] for r in with_eval if obj in r.results["per_object"]]
        episodes = sum(int(s["episodes"]) for s in per_seed)
        lines.append(f"| {obj} | {episodes} | " + " | ".join(mean_std_text([s[m] for s in per_seed]) for m in METRICS) + " |")
    return lines


def comparison_table(rows: Sequence[dict], confidence: float) -> list[str]:
    lines = [f"| {rows[0]['reference']} vs | metric | mean paired difference [{confidence:.0%} CI] | "
             f"P(improvement) | pairs | seeds |", "|---|---|---|---|---|---|"]
    for row in rows:
        lines.append(f"| {row['other']} | {METRIC_TITLES[row['metric']]} | {fmt(row['difference'])} "
                     f"[{fmt(row['ci_low'])}, {fmt(row['ci_high'])}] | {fmt(row['probability_of_improvement'], 2)} "
                     f"| {row['pairs']} | {row['seeds']} |")
    return lines


def robustness_table(name: str, grid) -> list[str]:
    masses, scales, values, seeds, episodes = grid
    lines = [f"**{name}**: success (%), {seeds_text(seeds)} x {episodes} episodes per cell; rows mass (kg), columns scale", "",
             "| mass \\ scale | " + " | ".join(f"{s:g}x" for s in scales) + " |", "|" + "---|" * (1 + len(scales))]
    for i, mass in enumerate(masses):
        lines.append(f"| {mass:g} | " + " | ".join(fmt(v) for v in values[i]) + " |")
    return lines
