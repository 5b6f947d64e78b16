"""Training runs side by side, per window of frames: a markdown table and, with ``--figure``, their curves.

    python bench/learning_windows.py none=outputs/runs/a heavy=outputs/runs/b [--window 100000]
        [--metrics success_rate,lift_rate,kl_approx] [--figure docs/figure.png] [--against none --from 1000000]

Each ``label=run_dir`` reads ``<run_dir>/metrics.jsonl`` (one record per PPO iteration). A window's value is
the mean over the iterations whose ``frames`` fall in (start, start + window]; a run shorter than a window
leaves its cell empty. The figure plots the first metric per window, one line per run (runs whose labels
share the text before a ``/`` share a colour: seeds of one setting). ``dexvip.report`` groups runs by method
and noise; this compares any runs, e.g. settings of one method that its groups would merge.

``--against none`` adds a table of ratios: each run labelled ``<setting>/<rest>`` against the run labelled
``none/<rest>`` (the same seed), in the first metric per window from ``--from`` frames on, in its mean over
those windows, and in evaluation success (``<run_dir>/eval/results.json``) where both runs have one; a
setting with several seeds gets a row more, its seeds' mean per window against their reference runs' mean.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

DEFAULT_METRICS = "success_rate,lift_rate,grasp_step_rate,kl_approx,entropy,explained_variance,loss_critic"


def read_metrics(run_dir: Path) -> list[dict]:
    path = run_dir / "metrics.jsonl"
    if not path.is_file():
        raise SystemExit(f"error: {path} not found")
    return [json.loads(line) for line in path.read_text().splitlines() if line.strip()]


def window_means(rows: list[dict], metric: str, window: int, windows: int) -> list[float | None]:
    """Mean of ``metric`` over the iterations of each window; ``None`` where the run has no record of it (a
    window it did not reach, or a metric its code did not log)."""
    frames = np.array([r["frames"] for r in rows])
    values = np.array([r.get(metric, np.nan) for r in rows], dtype=float)
    out: list[float | None] = []
    for k in range(windows):
        inside = (frames > k * window) & (frames <= (k + 1) * window) & ~np.isnan(values)
        out.append(float(values[inside].mean()) if inside.any() else None)
    return out


def table(runs: dict[str, list[dict]], metric: str, window: int, windows: int) -> list[str]:
    heads = [f"{k * window // 1000}–{(k + 1) * window // 1000}k" for k in range(windows)]
    lines = [f"**{metric}**", "", "| run | " + " | ".join(heads) + " |", "|---" * (windows + 1) + "|"]
    for label, rows in runs.items():
        cells = ["" if v is None else f"{v:.3g}" if abs(v) < 1e-3 and v else f"{v:.3f}"
                 for v in window_means(rows, metric, window, windows)]
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    return lines + [""]


def figure(runs: dict[str, list[dict]], metric: str, window: int, windows: int, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    settings = list(dict.fromkeys(label.split("/")[0] for label in runs))
    colours = {s: f"C{i}" for i, s in enumerate(settings)}
    styles = ["-", "--", ":", "-."]
    seen: dict[str, int] = {}
    fig, ax = plt.subplots(figsize=(7, 4))
    centres = (np.arange(windows) + 0.5) * window / 1e6
    for label, rows in runs.items():
        setting = label.split("/")[0]
        style = styles[seen.get(setting, 0) % len(styles)]
        seen[setting] = seen.get(setting, 0) + 1
        values = np.array([np.nan if v is None else v for v in window_means(rows, metric, window, windows)])
        ax.plot(centres, values, style, color=colours[setting], marker=".", label=label)
    ax.set_xlabel("frames (millions), window centres")
    ax.set_ylabel(f"{metric} (mean per {window // 1000}k-frame window)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)


def ratio(value: float | None, reference: float | None, digits: int = 3) -> str:
    if value is None or reference is None:
        return ""
    times = f"{value / reference:.3g}×" if reference else "n/a"
    return f"{value:.{digits}f} / {reference:.{digits}f} = {times}"


def evaluation_success(run_dir: Path) -> float | None:
    path = run_dir / "eval" / "results.json"
    return json.loads(path.read_text())["overall"]["success"] if path.is_file() else None


def against_table(runs: dict[str, list[dict]], dirs: dict[str, Path], reference: str, metric: str, window: int,
                  windows: int, start: int) -> list[str]:
    first = start // window
    heads = [f"{k * window / 1e6:.1f}–{(k + 1) * window / 1e6:.1f}M" for k in range(first, windows)]
    span = f"{first * window / 1e6:.1f}–{windows * window / 1e6:.1f}M"
    lines = [f"**{metric} against {reference}** (this run / the {reference} run of the same label after the `/`)", "",
             "| run | " + " | ".join(heads) + f" | mean {span} | evaluation success |", "|---" * (len(heads) + 3) + "|"]
    pairs: dict[str, list[tuple[str, str]]] = {}
    for label in runs:
        setting, sep, rest = label.partition("/")
        if sep and setting != reference and f"{reference}/{rest}" in runs:
            pairs.setdefault(setting, []).append((label, f"{reference}/{rest}"))

    def row(name: str, members: list[tuple[str, str]]) -> str:
        # Several seeds: each window's mean over the seeds against the same seeds' reference runs (a seed
        # without a record in that window leaves the cell empty).
        mine = mean_over(runs, [label for label, _ in members], metric, window, windows)[first:]
        theirs = mean_over(runs, [base for _, base in members], metric, window, windows)[first:]
        cells = [ratio(a, b) for a, b in zip(mine, theirs)]
        paired = [(a, b) for a, b in zip(mine, theirs) if a is not None and b is not None]
        mean = ratio(*map(float, np.mean(paired, axis=0))) if paired else ""
        evaluations = [(evaluation_success(dirs[label]), evaluation_success(dirs[base])) for label, base in members]
        evaluation = (ratio(*map(float, np.mean(evaluations, axis=0)), digits=1)
                      if all(a is not None and b is not None for a, b in evaluations) else "")
        return f"| {name} | " + " | ".join(cells) + f" | {mean} | {evaluation} |"

    for setting, members in pairs.items():
        lines += [row(label, [(label, base)]) for label, base in members]
        if len(members) > 1:
            lines.append(row(f"{setting}, mean of {len(members)} seeds", members))
    return lines + [""]


def mean_over(runs: dict[str, list[dict]], labels: list[str], metric: str, window: int,
              windows: int) -> list[float | None]:
    """Per window, the mean of ``labels``' window means; ``None`` where any of them has no record."""
    columns = [window_means(runs[label], metric, window, windows) for label in labels]
    return [None if None in values else float(np.mean(values)) for values in zip(*columns)]


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("runs", nargs="+", help="label=run_dir")
    parser.add_argument("--window", type=int, default=100_000, help="frames per window")
    parser.add_argument("--metrics", default=DEFAULT_METRICS, help="comma-separated metrics.jsonl keys")
    parser.add_argument("--figure", type=Path, help="write the first metric's curves to this PNG")
    parser.add_argument("--against", help="the setting (label before the /) the other runs are divided by")
    parser.add_argument("--from", dest="start", type=int, default=0, help="with --against: the first window's start")
    args = parser.parse_args(argv)
    runs: dict[str, list[dict]] = {}
    dirs: dict[str, Path] = {}
    for item in args.runs:
        label, sep, run_dir = item.partition("=")
        if not sep:
            raise SystemExit(f"error: {item!r} is not label=run_dir")
        runs[label], dirs[label] = read_metrics(Path(run_dir)), Path(run_dir)
    last = max(rows[-1]["frames"] for rows in runs.values() if rows)
    windows = -(-last // args.window)
    metrics = args.metrics.split(",")
    for metric in metrics:
        print("\n".join(table(runs, metric, args.window, windows)))
    if args.against:
        print("\n".join(against_table(runs, dirs, args.against, metrics[0], args.window, windows, args.start)))
    if args.figure:
        figure(runs, metrics[0], args.window, windows, args.figure)
        print(f"figure: {args.figure}", file=sys.stderr)


if __name__ == "__main__":
    main()
