"""The whole report: read the runs, draw the figures, write ``README.md`` and ``summary.csv``."""

from __future__ import annotations

import csv
import dataclasses
import math
import os
import shlex
from collections import Counter
from collections.abc import Sequence
from pathlib import Path
from typing import Any, Optional

from omegaconf import MISSING, OmegaConf

from dexvip import paths
from dexvip.reporting.compact import COMPACT_FILES, read_compact, write_compact
from dexvip.reporting.comparisons import BASELINE, comparison_rows, headline
from dexvip.reporting.figures import (
    plot_learning_speed,
    plot_metric_bars,
    plot_robustness,
    plot_seed_values,
    plot_training_curves,
    plot_tsne,
    tsne_priors,
)
from dexvip.reporting.oracle import ORACLE_BESIDE, load_oracle, oracle_section
from dexvip.reporting.questions import LEARNING_WINDOW, learning_curve, noisy_groups, questions
from dexvip.reporting.runs import (
    ReportError,
    RunData,
    evaluated,
    find_runs,
    group_runs,
    group_summary,
    load_run,
    robustness_grid,
)
from dexvip.reporting.tables import (
    comparison_table,
    interval_table,
    per_object_table,
    robustness_table,
    summary_table,
    unseen_groups,
)


@dataclasses.dataclass
class ReportConfig:
    """Schema of ``conf/report.yaml``."""

    dirs: Any = dataclasses.field(default_factory=list)
    tables: Optional[str] = None
    out_dir: Optional[str] = None
    reference: Optional[str] = None
    priors_file: Optional[str] = None
    oracle_results: Optional[str] = None
    confidence: float = MISSING
    resamples: int = MISSING
    seed: int = MISSING
    tsne_perplexity: float = MISSING


def command_line(rcfg: ReportConfig, source: str, out: Path) -> str:
    """The command that writes this report again: ``source`` (``dirs=[...]`` or ``tables=<dir>``), out_dir, and
    the options that differ from ``conf/report.yaml``'s."""
    defaults = OmegaConf.load(paths.conf_dir() / "report.yaml")
    overrides = [source, f"out_dir={out}"]
    overrides += [f"{key}={value}" for key in ("reference", "priors_file", "oracle_results", "confidence", "resamples",
                                               "seed", "tsne_perplexity") if (value := getattr(rcfg, key)) != defaults[key]]
    return "python -m dexvip.report " + " ".join(shlex.quote(o) for o in overrides)


def code_versions(runs: Sequence[RunData]) -> list[str]:
    """One line per distinct code version of the runs (``unknown``: no ``summary.json`` or an older one), with its
    number of runs, the most frequent first."""
    counts = Counter(r.code_version or "unknown" for r in runs)
    return [f"- `{version}`: {n} run{'' if n == 1 else 's'}" for version, n in counts.most_common()]


def training_commands(groups: dict[str, list[RunData]]) -> list[str]:
    """One line per group and distinct training command line (``.hydra/overrides.yaml``), its seeds as one
    multirun sweep; runs without the file are named as such."""
    lines = []
    for name, runs in groups.items():
        seeds: dict[tuple[str, ...], list[int]] = {}
        unknown = []
        for run in runs:
            if run.overrides is None:
                unknown.append(run.seed)
                continue
            others = tuple(o for o in run.overrides if not o.startswith("seed="))
            seeds.setdefault(others, []).append(run.seed)
        for others, group_seeds in seeds.items():
            command = ["python", "-m", "dexvip.train", "-m", *others, f"seed={','.join(map(str, sorted(group_seeds)))}"]
            lines.append(f"- {name}: `{' '.join(shlex.quote(c) for c in command)}`")
        if unknown:
            lines.append(f"- {name}: seeds {', '.join(map(str, sorted(unknown)))} without `.hydra/overrides.yaml`")
    return lines


def question_figures(groups: dict[str, list[RunData]], reference: str, out: Path) -> list[tuple]:
    """One figure per question of the paper, each seed beside the mean: (title, file or None, caption, why not
    drawn)."""
    noisy = noisy_groups(groups, reference)
    baseline_curve = learning_curve(groups.get(BASELINE, []), LEARNING_WINDOW)
    level = baseline_curve[-1][1] if baseline_curve else None
    posture_groups = [reference, BASELINE, "noprior"]
    return [
        ("Question: Posture", plot_seed_values(groups, posture_groups, "posture", out / "question_posture.png",
                                                f"Posture: {reference} against {BASELINE} and noprior"),
         "each seed's Posture (dots) and the mean over seeds (bar)",
         f"fewer than two of {', '.join(posture_groups)} have a Posture (a successful grasp in evaluation)"),
        ("Question: Success", plot_seed_values(groups, [reference, BASELINE], "success", out / "question_success.png",
                                                f"Success: {reference} against {BASELINE}"),
         "each seed's Success (dots) and the mean over seeds (bar)", f"{reference} or {BASELINE} not evaluated"),
        ("Question: speed of learning", plot_learning_speed(groups, reference, BASELINE, level,
                                                            out / "question_speed.png"),
         f"training success of {reference} and {BASELINE}: mean over seeds (thick), ±1 std, each seed (thin); "
         f"dashed: {BASELINE}'s final {LEARNING_WINDOW // 1000}k-frame window",
         f"{reference} or {BASELINE} has no metrics.jsonl"),
        ("Question: success under noise", plot_seed_values(groups, [reference, *noisy], "success",
                                                           out / "question_noise.png",
                                                           f"Success of {reference} without and with noise"),
         "each seed's Success (dots) and the mean over seeds (bar)", f"no evaluated {reference} runs under noise"),
    ]


def figure_sections(groups: dict[str, list[RunData]], reference: str, priors, out: Path, perplexity: float,
                    seed: int) -> list[str]:
    """Draw the figures into ``out``; their sections, or why one is not drawn."""
    figures = [
        ("Training curves", plot_training_curves(groups, out / "training_curves.png"),
         "training success rate vs frames; mean over seeds, ±1 std shaded, each seed thin (seeds in the legend)",
         "no run has metrics.jsonl"),
        ("Metrics per method (Fig. 5)", plot_metric_bars(groups, out / "metrics.png"),
         "mean ± std over seeds (n per bar); hatched: noisy sensing and actuation",
         "no run has eval/results.json"),
    ]
    figures += question_figures(groups, reference, out)
    tsne_file, tsne_caption = plot_tsne(groups, reference, priors, out / "tsne.png", perplexity, seed)
    figures.append(("TSNE of hand poses (Supp. C)", tsne_file, tsne_caption, tsne_caption))
    figures.append(("Robustness to object mass and scale (Supp. E.2)", plot_robustness(groups, out / "robustness.png"),
                    "success per (mass, scale) cell, mean over seeds", "no run has eval/robustness.json"))
    lines = []
    for title, file, caption, missing in figures:
        lines += ["", f"## {title}", ""]
        lines += [f"![{title}]({file})", "", caption] if file else [f"Not drawn: {missing}."]
    return lines


def build_report(rcfg: ReportConfig) -> Path:
    """Read the runs of ``rcfg.dirs``, write every figure, ``README.md`` and ``summary.csv`` to the output dir,
    return it."""
    dirs = [rcfg.dirs] if isinstance(rcfg.dirs, (str, os.PathLike)) else list(rcfg.dirs)
    if bool(dirs) == (rcfg.tables is not None):
        raise ReportError("give dirs=[<sweep or run dir>,...] or tables=<a report's folder>, one of the two")
    if dirs:
        runs = [load_run(path) for path in find_runs(dirs)]
        source, origin = f"dirs=[{','.join(str(d) for d in dirs)}]", ", ".join(str(d) for d in dirs)
    else:
        runs = read_compact(rcfg.tables)
        source, origin = f"tables={rcfg.tables}", f"the compact tables in {rcfg.tables}"
    groups = group_runs(runs)
    reference = rcfg.reference or ("dexvip" if "dexvip" in groups else next(iter(groups)))
    if reference not in groups:
        raise ReportError(f"reference '{reference}' is none of the methods found: {', '.join(groups)}")
    out = Path(rcfg.out_dir) if rcfg.out_dir else Path(dirs[0] if dirs else rcfg.tables) / "report"
    # An oracle evaluation kept beside the report is its reference unless another is named.
    oracle_path = rcfg.oracle_results or (str(out / ORACLE_BESIDE) if (out / ORACLE_BESIDE).is_file() else None)
    oracle = load_oracle(oracle_path) if oracle_path else None
    out.mkdir(parents=True, exist_ok=True)
    priors = tsne_priors(rcfg.priors_file or next((r.priors_path for r in runs if r.priors_path), None))
    conf, resamples, seed = float(rcfg.confidence), int(rcfg.resamples), int(rcfg.seed)
    comparisons = comparison_rows(groups, reference, conf, resamples, seed)

    lines = ["# dexvip report", "", f"{len(runs)} runs from {origin}; reference method {reference}.", "",
             "## Summary", "",
             f"Mean ± std over the evaluated seeds of each group (episode reward: the mean return of an evaluation "
             f"episode). Last line: the probability that {reference} does better than {BASELINE} on a seed pair "
             f"(ties half), on Posture and Success (Paired comparisons below).", ""]
    lines += summary_table(groups, headline(comparisons, reference))
    lines += ["", "## Questions", ""] + questions(groups, comparisons, reference, conf, resamples, seed)
    lines += ["", "## Runs", "", "Groups (method, variant reward, noise) and their runs:", ""]
    lines += [f"- **{name}**: {len(g)} run{'' if len(g) == 1 else 's'} (seeds {', '.join(str(r.seed) for r in g)}), "
              f"{len(evaluated(g))} evaluated" for name, g in groups.items()]
    lines += figure_sections(groups, reference, priors, out, float(rcfg.tsne_perplexity), seed)
    lines += ["", "## Results", ""] + interval_table(groups, conf, resamples, seed)
    lines += ["", "## Per object", ""]
    for name, group in groups.items():
        if evaluated(group):
            lines += per_object_table(name, group) + [""]
    unseen = unseen_groups(groups)
    if unseen:
        lines += ["## Objects never trained on", "", "Each group on its training objects, then on each object set it was "
                  "evaluated on without training on it (`python -m dexvip.evaluate objects=<set>`, the same checkpoint).",
                  ""] + interval_table(unseen, conf, resamples, seed) + [""]
        for name, group in unseen.items():
            if name.endswith("(never trained on)") and evaluated(group):
                lines += per_object_table(name, group) + [""]
    lines += ["## Paired comparisons", ""]
    if comparisons:
        lines += [f"Differences {reference} − other over seed pairs (the runs of the same seed rank, each scored "
                  f"over the episodes both ran: same object and yaw; Functionality and Posture: episodes both "
                  f"grasped), bootstrap {conf:.0%} interval over the pairs ({resamples} resamples) and probability "
                  f"that {reference} does better on a seed pair (ties half).", ""]
        lines += comparison_table(comparisons, conf)
    else:
        lines.append(f"No other method evaluated under the noise of '{reference}'.")
    grids = {name: grid for name, g in groups.items() if (grid := robustness_grid(g)) is not None}
    if grids:
        lines += ["", "## Robustness"]
        for name, grid in grids.items():
            lines += [""] + robustness_table(name, grid)
    if oracle is not None:
        lines += ["", "## The scripted oracle (reference for Functionality and Posture)", ""]
        lines += oracle_section(oracle_path, oracle, runs)
    lines += ["", "## Reproduce", "", "```bash", command_line(rcfg, source, out), "```", "",
              f"The same report from the compact tables beside it (`{', '.join(COMPACT_FILES)}`), without the run "
              "folders:", "", "```bash", command_line(rcfg, f"tables={out}", out), "```", "",
              "The runs' training commands (each run's `.hydra/overrides.yaml`):", ""] + training_commands(groups)
    lines += ["", "Code versions of the runs (`summary.json`, written when training ends; `-dirty`: files differed "
              "from the commit):", ""] + code_versions(runs)
    (out / "README.md").write_text("\n".join(lines) + "\n")
    _write_summary_csv(out / "summary.csv", groups)
    write_compact(out, runs)
    return out


def _write_summary_csv(path: Path, groups: dict[str, list[RunData]]) -> None:
    rows = []
    for runs in groups.values():
        summary = group_summary(runs)
        if not summary["seeds"]:
            continue
        row = {"method": runs[0].method, "reward": runs[0].reward or "", "noise": runs[0].noise,
               "noise_schedule": runs[0].noise_schedule or "",
               "seeds": summary["seeds"], "episodes": summary["episodes"]}
        for key, stats in summary["metrics"].items():
            row[f"{key}_mean"] = "" if not math.isfinite(stats["mean"]) else round(stats["mean"], 4)
            row[f"{key}_std"] = "" if not math.isfinite(stats["std"]) else round(stats["std"], 4)
        rows.append(row)
    if rows:
        with path.open("w", newline="") as handle:
            writer = csv.DictWriter(handle, fieldnames=list(rows[0]))
            writer.writeheader()
            writer.writerows(rows)
