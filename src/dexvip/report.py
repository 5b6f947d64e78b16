"""Figures and tables from run and sweep dirs: ``python -m dexvip.report dirs=[<sweep or run>,...]``.

A run dir holds ``metrics.jsonl`` (training) and/or ``eval/`` (``python -m dexvip.evaluate``); a sweep dir holds
runs at any depth. Runs group by method and noise (from ``eval/results.json``, else ``.hydra/config.yaml``);
the runs of a group are its seeds. Written to ``out_dir`` (default ``<first dir>/report``), indexed by
``index.md``:

- ``training_curves.png``: training success rate vs frames, one line per group (mean over seeds, ±1 std shaded);
- ``metrics.png``: the four metrics per method, mean ± std over seeds, noisy runs hatched beside clean ones
  (the paper's Fig. 5);
- ``tsne.png``: TSNE of the priors' human hand poses and of the robot's final hand poses (successful grasps of
  the reference method) with the priors' target poses (Supp. C);
- ``robustness.png``: success over object mass × scale per group (Supp. E.2);
- ``index.md``: those figures and tables of mean ± std over seeds, bootstrap confidence intervals over
  episodes, per-object results, and paired comparisons of the reference method with the others (bootstrap
  interval of the mean paired difference and probability of improvement, TorchRL's ``paired_comparison``),
  each number with its seeds and episodes.

Paired episodes: the same object and yaw of the same seed rank (the k-th seed of one group against the k-th
of the other), so they differ only by the method. Functionality and Posture pair the episodes
both methods grasped.
"""

from __future__ import annotations

import csv
import dataclasses
import json
import logging
import math
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any, Optional

import numpy as np
from omegaconf import MISSING, OmegaConf
from omegaconf.errors import OmegaConfBaseException

from dexvip.errors import UserError
from dexvip.logs import read_metrics
from dexvip.metrics import METRICS, aggregate_summaries, bootstrap_interval, mean_std, paired_difference

log = logging.getLogger("dexvip.report")

METRIC_TITLES = {"success": "Success", "stability": "Stability", "functionality": "Functionality", "posture": "Posture"}
EPISODE_COLUMNS = {"success": "success", "stability": "stable", "functionality": "functional", "posture": "posture"}


class ReportError(UserError):
    """Bad input to the report (no runs found, unreadable file); the message is one line."""


@dataclasses.dataclass
class ReportConfig:
    """Schema of ``conf/report.yaml``."""

    dirs: Any = dataclasses.field(default_factory=list)
    out_dir: Optional[str] = None
    reference: Optional[str] = None
    priors_file: Optional[str] = None
    confidence: float = MISSING
    resamples: int = MISSING
    seed: int = MISSING
    tsne_perplexity: float = MISSING


# ----- reading runs ---------------------------------------------------------------------------------------
@dataclasses.dataclass
class RunData:
    """What a run dir holds; ``None`` for what it lacks."""

    path: Path
    method: str
    noise: str
    seed: int
    metrics: list[dict]
    results: dict | None
    episodes: list[dict] | None
    robustness: dict | None
    poses: dict | None
    priors_path: str | None

    @property
    def group(self) -> str:
        return group_name(self.method, self.noise)


def group_name(method: str, noise: str) -> str:
    return method if noise in ("none", "") else f"{method} (noise {noise})"


def is_run_dir(path: Path) -> bool:
    return (path / "metrics.jsonl").is_file() or (path / "eval" / "results.json").is_file()


def find_runs(dirs: Sequence[str | os.PathLike]) -> list[Path]:
    """Run dirs among ``dirs`` and below them (sorted, no duplicates)."""
    found: list[Path] = []
    for entry in dirs:
        root = Path(entry)
        if not root.is_dir():
            raise ReportError(f"not a directory: {root}")
        if is_run_dir(root):
            runs = [root]
        else:
            runs = sorted({p.parent for p in root.rglob("metrics.jsonl")} |
                          {p.parent.parent for p in root.rglob("eval/results.json")})
        if not runs:
            raise ReportError(f"no run found in {root} (a run dir holds metrics.jsonl or eval/results.json)")
        found += runs
    return list(dict.fromkeys(p.resolve() for p in found))


def _read_json(path: Path) -> dict | None:
    if not path.is_file():
        return None
    try:
        return json.loads(path.read_text())
    except (OSError, json.JSONDecodeError) as error:
        raise ReportError(f"{path}: not readable JSON ({error})") from None


def _read_episodes(path: Path) -> list[dict] | None:
    if not path.is_file():
        return None
    with path.open(newline="") as handle:
        return list(csv.DictReader(handle))


def _read_poses(path: Path) -> dict | None:
    if not path.is_file():
        return None
    with np.load(path, allow_pickle=False) as data:
        return {key: data[key] for key in data.files}


def load_run(path: Path) -> RunData:
    results = _read_json(path / "eval" / "results.json")
    hydra_cfg = path / ".hydra" / "config.yaml"
    cfg = OmegaConf.load(hydra_cfg) if hydra_cfg.is_file() else None
    if results is not None:
        info = results["run"]
        method, noise, seed, priors = info["method"], info["noise"], int(info["seed"]), info.get("priors")
    elif cfg is not None:
        method, noise, seed = cfg.method.name, cfg.noise.name, int(cfg.seed)
        priors = None
    else:
        raise ReportError(f"{path}: neither eval/results.json nor .hydra/config.yaml says which method this run is")
    if priors is None and cfg is not None:
        try:
            priors = OmegaConf.select(cfg, "priors.path")
        except OmegaConfBaseException:  # an unresolvable interpolation: no priors from this run
            priors = None
    metrics_path = path / "metrics.jsonl"
    return RunData(
        path=path, method=method, noise=noise, seed=seed,
        metrics=read_metrics(metrics_path) if metrics_path.is_file() else [],
        results=results, episodes=_read_episodes(path / "eval" / "episodes.csv"),
        robustness=_read_json(path / "eval" / "robustness.json"), poses=_read_poses(path / "eval" / "final_poses.npz"),
        priors_path=priors,
    )


def group_runs(runs: Sequence[RunData]) -> dict[str, list[RunData]]:
    groups: dict[str, list[RunData]] = {}
    for run in sorted(runs, key=lambda r: (r.method, r.noise != "none", r.noise, r.seed)):
        groups.setdefault(run.group, []).append(run)
    return groups


# ----- numbers --------------------------------------------------------------------------------------------
def _fmt(value: float | None, digits: int = 1) -> str:
    return "–" if value is None or not math.isfinite(value) else f"{value:.{digits}f}"


def _mean_std_text(values: Sequence[float | None]) -> str:
    mean, std, n = mean_std(values)
    return "–" if n == 0 else f"{mean:.1f} ± {std:.1f}"


def _episode_value(row: dict, metric: str) -> float | None:
    raw = row[EPISODE_COLUMNS[metric]]
    if raw in ("", None):
        return None
    value = float(raw)
    return value if metric == "posture" else 100.0 * value


def evaluated(runs: Sequence[RunData]) -> list[RunData]:
    return [r for r in runs if r.results is not None]


def group_summary(runs: Sequence[RunData]) -> dict:
    with_eval = evaluated(runs)
    return {
        "seeds": len(with_eval),
        "episodes": sum(int(r.results["episodes"]) for r in with_eval),
        "metrics": aggregate_summaries([r.results["overall"] for r in with_eval]),
    }


def episode_values(runs: Sequence[RunData], metric: str) -> list[float]:
    return [v for r in evaluated(runs) if r.episodes for row in r.episodes
            if (v := _episode_value(row, metric)) is not None]


def _condition(row: dict) -> tuple[str, float]:
    """What an episode's outcome depends on besides the policy: the object and its yaw (degrees)."""
    return row["object"], round(float(row["yaw_deg"]), 3)


def _seeds(count: int) -> str:
    return f"{count} seed{'' if count == 1 else 's'}"


def paired_values(first: Sequence[RunData], second: Sequence[RunData], metric: str) -> tuple[list, list, int]:
    """Values of the episodes both groups ran (same seed rank, object and yaw), where both are defined; and
    the number of seed pairs."""
    a_runs, b_runs = [r for r in evaluated(first) if r.episodes], [r for r in evaluated(second) if r.episodes]
    a_values, b_values = [], []
    for a, b in zip(a_runs, b_runs):
        b_rows = {_condition(row): row for row in b.episodes}
        for row in a.episodes:
            other = b_rows.get(_condition(row))
            if other is None:
                continue
            va, vb = _episode_value(row, metric), _episode_value(other, metric)
            if va is not None and vb is not None:
                a_values.append(va)
                b_values.append(vb)
    return a_values, b_values, min(len(a_runs), len(b_runs))


# ----- figures --------------------------------------------------------------------------------------------
def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib import pyplot

    return pyplot


def plot_training_curves(groups: dict[str, list[RunData]], path: Path) -> str | None:
    """Success rate (%) vs frames per group: mean over seeds, ±1 std shaded. ``None`` if no run has metrics."""
    plt = _pyplot()
    figure, axis = plt.subplots(figsize=(7, 4.5))
    drawn = 0
    for name, runs in groups.items():
        curves = [(np.array([r["frames"] for r in run.metrics], float),
                   np.array([100.0 * (r.get("success_rate") or 0.0) for r in run.metrics]))
                  for run in runs if run.metrics]
        if not curves:
            continue
        end = min(frames[-1] for frames, _ in curves)
        grid = np.unique(np.concatenate([frames[frames <= end] for frames, _ in curves]))
        values = np.stack([np.interp(grid, frames, success) for frames, success in curves])
        mean = values.mean(axis=0)
        line, = axis.plot(grid, mean, label=f"{name} ({len(curves)} seed{'s' if len(curves) > 1 else ''})")
        if len(curves) > 1:
            std = values.std(axis=0, ddof=1)
            axis.fill_between(grid, mean - std, mean + std, color=line.get_color(), alpha=0.25)
        drawn += 1
    if not drawn:
        plt.close(figure)
        return None
    axis.set_xlabel("frames (agent steps)")
    axis.set_ylabel("training success rate (%)")
    axis.set_title("Training curves (mean over seeds, ±1 std shaded)")
    axis.legend(fontsize=8)
    axis.grid(alpha=0.3)
    figure.tight_layout()
    figure.savefig(path, dpi=110)
    plt.close(figure)
    return path.name


def plot_metric_bars(groups: dict[str, list[RunData]], path: Path) -> str | None:
    """The four metrics per method (mean ± std over seeds); noisy groups hatched beside the clean one."""
    summaries = {name: (runs[0].method, runs[0].noise, group_summary(runs)) for name, runs in groups.items()
                 if evaluated(runs)}
    if not summaries:
        return None
    plt = _pyplot()
    methods = list(dict.fromkeys(method for method, _, _ in summaries.values()))
    noises = list(dict.fromkeys(noise for _, noise, _ in summaries.values()))
    noises.sort(key=lambda n: (n != "none", n))
    width = 0.8 / len(noises)
    colours = {m: plt.get_cmap("tab10")(i % 10) for i, m in enumerate(methods)}
    figure, axes = plt.subplots(1, len(METRICS), figsize=(3.2 * len(METRICS) + 1, 4.2), sharey=True)
    for axis, metric in zip(axes, METRICS):
        for j, noise in enumerate(noises):
            for i, method in enumerate(methods):
                entry = summaries.get(group_name(method, noise))
                if entry is None:
                    continue
                stats = entry[2]["metrics"][metric]
                if stats["runs"] == 0:
                    continue
                x = i + (j - (len(noises) - 1) / 2) * width
                axis.bar(x, stats["mean"], width, yerr=stats["std"] if stats["runs"] > 1 else None, capsize=3,
                         color=colours[method], alpha=1.0 if noise == "none" else 0.45,
                         hatch=None if noise == "none" else "//", edgecolor="black", linewidth=0.5)
                axis.text(x, 1, f"n={stats['runs']}", ha="center", va="bottom", fontsize=6, rotation=90)
        axis.set_xticks(range(len(methods)))
        axis.set_xticklabels(methods, rotation=30, ha="right", fontsize=8)
        axis.set_title(METRIC_TITLES[metric])
        axis.set_ylim(0, 100)
        axis.grid(axis="y", alpha=0.3)
    axes[0].set_ylabel("%  (mean ± std over seeds)")
    legend = [plt.Rectangle((0, 0), 1, 1, facecolor="grey", alpha=1.0 if n == "none" else 0.45,
                            hatch=None if n == "none" else "//", edgecolor="black") for n in noises]
    figure.legend(legend, [f"noise {n}" for n in noises], loc="upper right", fontsize=8)
    figure.suptitle("Grasping metrics per method (n = seeds)")
    figure.tight_layout(rect=(0, 0, 0.92, 0.95))
    figure.savefig(path, dpi=110)
    plt.close(figure)
    return path.name


def _load_priors(path: str | None):
    if path is None:
        return None
    from dexvip.evaluation.posture import resolve_priors_path

    try:
        from dexvip.priors import load_priors

        return load_priors(resolve_priors_path(path))
    except (ImportError, OSError, ValueError) as error:
        log.warning("priors unavailable for the TSNE (%s)", str(error).splitlines()[0])
        return None


def plot_tsne(groups: dict[str, list[RunData]], reference: str, priors, path: Path, perplexity: float,
              seed: int) -> tuple[str | None, str]:
    """Human poses (priors' medoid hands) | robot final hand poses of the reference group (successful grasps,
    else all) with the priors' target poses. Returns the file name (or None) and a caption."""
    # The priors' own TSNE helpers: the same hand normalisation (palm length, palm frame) as ``dexvip.priors tsne``.
    from dexvip.priors.tsne import embed, human_features
    from dexvip.sim.adroit_model import ARM_JOINTS

    runs = [r for r in groups.get(reference, []) if r.poses is not None]
    if not runs:
        return None, f"no final poses of '{reference}' (eval/final_poses.npz)"
    joints = np.concatenate([r.poses["joint_pos"] for r in runs])
    objects = np.concatenate([r.poses["object"].astype(str) for r in runs])
    success = np.concatenate([r.poses["success"].astype(bool) for r in runs])
    keep = np.isfinite(joints).all(axis=1) & (success if success.any() else True)
    which = "successful grasps" if success.any() else "all episodes (no successful grasp)"
    joints, objects = joints[keep], objects[keep]
    hand = slice(len(ARM_JOINTS), None)
    target_names = [name for name in dict.fromkeys(objects) if priors is not None and name in priors.objects]
    robot = np.concatenate([joints[:, hand]] + [priors.target_pose(n)[None, hand] for n in target_names])
    if len(robot) < 3:
        return None, f"fewer than 3 robot poses of '{reference}'"
    plt = _pyplot()
    figure, axes = plt.subplots(1, 2, figsize=(12, 5.5))
    names = sorted(set(objects) | (set(priors.objects) if priors is not None else set()))
    colours = {n: plt.get_cmap("tab20")(i % 20) for i, n in enumerate(names)}
    human_note = "no priors file: no human poses"
    if priors is not None and len(priors.objects) >= 3:
        human_names = list(priors.objects)
        xy = embed(human_features(np.stack([priors.objects[n].human_keypoints for n in human_names])), seed, perplexity)
        for (x, y), name in zip(xy, human_names):
            axes[0].scatter(x, y, color=colours[name], s=40)
            axes[0].annotate(name, (x, y), fontsize=6)
        human_note = f"{len(human_names)} objects' consensus human poses (priors)"
    axes[0].set_title(f"human hand poses\n{human_note}", fontsize=9)
    xy = embed(robot.astype(np.float64), seed, perplexity)
    agent_xy, target_xy = xy[: len(joints)], xy[len(joints):]
    for name in dict.fromkeys(objects):
        mask = objects == name
        axes[1].scatter(agent_xy[mask, 0], agent_xy[mask, 1], s=12, color=colours[name], label=name)
    for (x, y), name in zip(target_xy, target_names):
        axes[1].scatter(x, y, s=160, marker="*", color=colours[name], edgecolors="black")
    axes[1].set_title(f"robot final hand poses: {reference}, {which}\n"
                      f"{len(joints)} episodes, {len(runs)} seeds; stars: target poses", fontsize=9)
    for axis in axes:
        axis.set_xticks([])
        axis.set_yticks([])
    handles, labels = axes[1].get_legend_handles_labels()
    if handles:
        figure.legend(handles, labels, loc="center right", fontsize=7)
    figure.suptitle("TSNE over hand poses")
    figure.tight_layout(rect=(0, 0, 0.88, 0.95))
    figure.savefig(path, dpi=110)
    plt.close(figure)
    return path.name, f"{reference}: {len(joints)} final poses ({which}) from {len(runs)} seeds; {human_note}"


def robustness_grid(runs: Sequence[RunData]) -> tuple[list[float], list[float], np.ndarray, int, int] | None:
    """Mean success (%) over the group's seeds per (mass, scale) cell, with seeds and episodes per cell."""
    grids = [r.robustness for r in runs if r.robustness is not None]
    if not grids:
        return None
    masses, scales = grids[0]["masses"], grids[0]["scales"]
    values = np.full((len(grids), len(masses), len(scales)), np.nan)
    for g, grid in enumerate(grids):
        for cell in grid["cells"]:
            if cell["mass"] in masses and cell["scale"] in scales:
                success = cell["overall"]["success"]
                values[g, masses.index(cell["mass"]), scales.index(cell["scale"])] = np.nan if success is None else success
    episodes = int(grids[0]["cells"][0]["overall"]["episodes"]) if grids[0]["cells"] else 0
    with np.errstate(all="ignore"):
        return masses, scales, np.nanmean(values, axis=0), len(grids), episodes


def plot_robustness(groups: dict[str, list[RunData]], path: Path) -> str | None:
    grids = {name: grid for name, runs in groups.items() if (grid := robustness_grid(runs)) is not None}
    if not grids:
        return None
    plt = _pyplot()
    figure, axes = plt.subplots(1, len(grids), figsize=(4.6 * len(grids) + 1, 4.4), squeeze=False, layout="constrained")
    for axis, (name, (masses, scales, values, seeds, episodes)) in zip(axes[0], grids.items()):
        image = axis.imshow(values, vmin=0, vmax=100, cmap="viridis", origin="lower")
        for i in range(len(masses)):
            for j in range(len(scales)):
                axis.text(j, i, _fmt(values[i, j], 0), ha="center", va="center", fontsize=8,
                          color="white" if not np.isfinite(values[i, j]) or values[i, j] < 60 else "black")
        axis.set_xticks(range(len(scales)))
        axis.set_xticklabels([f"{s:g}x" for s in scales])
        axis.set_yticks(range(len(masses)))
        axis.set_yticklabels([f"{m:g}" for m in masses])
        axis.set_xlabel("object scale")
        axis.set_ylabel("object mass (kg)")
        axis.set_title(f"{name}\n{_seeds(seeds)} x {episodes} episodes per cell", fontsize=9)
    figure.colorbar(image, ax=axes[0].tolist(), label="success (%)")
    figure.suptitle("Robustness to object mass and scale")
    figure.savefig(path, dpi=110)
    plt.close(figure)
    return path.name


# ----- tables ---------------------------------------------------------------------------------------------
def summary_table(groups: dict[str, list[RunData]], confidence: float, resamples: int, seed: int) -> list[str]:
    header = "| method | seeds | episodes | " + " | ".join(METRIC_TITLES[m] for m in METRICS) + " | lift | reward |"
    lines = [header, "|" + "---|" * (5 + len(METRICS))]
    for name, runs in groups.items():
        summary = group_summary(runs)
        if not summary["seeds"]:
            continue
        stats = summary["metrics"]
        cells = [_mean_std_text([r.results["overall"][m] for r in evaluated(runs)]) for m in METRICS]
        lines.append(f"| {name} | {summary['seeds']} | {summary['episodes']} | " + " | ".join(cells)
                     + f" | {_fmt(stats['lift_rate']['mean'])} | {_fmt(stats['episode_reward']['mean'], 2)} |")
    lines += ["", f"Bootstrap {confidence:.0%} intervals of the mean over all episodes of a method (seeds pooled; "
              f"{resamples} resamples):", "",
              "| method | " + " | ".join(METRIC_TITLES[m] for m in METRICS) + " |", "|" + "---|" * (1 + len(METRICS))]
    for name, runs in groups.items():
        if not evaluated(runs):
            continue
        cells = []
        for metric in METRICS:
            mean, low, high, n = bootstrap_interval(episode_values(runs, metric), confidence, resamples, seed)
            cells.append("–" if n == 0 else f"{mean:.1f} [{low:.1f}, {high:.1f}] (n={n}, {_seeds(len(evaluated(runs)))})")
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    return lines


def per_object_table(name: str, runs: Sequence[RunData]) -> list[str]:
    with_eval = evaluated(runs)
    objects = list(dict.fromkeys(obj for r in with_eval for obj in r.results["per_object"]))
    lines = [f"**{name}** ({_seeds(len(with_eval))}; mean ± std over seeds)", "",
             "| object | episodes (all seeds) | " + " | ".join(METRIC_TITLES[m] for m in METRICS) + " |",
             "|" + "---|" * (2 + len(METRICS))]
    for obj in objects:
        per_seed = [r.results["per_object"][obj] for r in with_eval if obj in r.results["per_object"]]
        episodes = sum(int(s["episodes"]) for s in per_seed)
        lines.append(f"| {obj} | {episodes} | " + " | ".join(_mean_std_text([s[m] for s in per_seed]) for m in METRICS) + " |")
    return lines


def comparison_rows(groups: dict[str, list[RunData]], reference: str, confidence: float, resamples: int,
                    seed: int) -> list[dict]:
    """Paired comparisons of ``reference`` with every other group evaluated under the same noise."""
    ref_runs = groups.get(reference, [])
    if not evaluated(ref_runs):
        return []
    noise = ref_runs[0].noise
    rows = []
    for name, runs in groups.items():
        if name == reference or not evaluated(runs) or runs[0].noise != noise:
            continue
        for metric in METRICS:
            first, second, seeds = paired_values(ref_runs, runs, metric)
            result = paired_difference(first, second, confidence, resamples, seed)
            rows.append({"reference": reference, "other": name, "metric": metric, "seeds": seeds, **result})
    return rows


def comparison_table(rows: Sequence[dict], confidence: float) -> list[str]:
    lines = [f"| {rows[0]['reference']} vs | metric | mean paired difference [{confidence:.0%} CI] | "
             f"P(improvement) | pairs | seeds |", "|---|---|---|---|---|---|"]
    for row in rows:
        lines.append(f"| {row['other']} | {METRIC_TITLES[row['metric']]} | {_fmt(row['difference'])} "
                     f"[{_fmt(row['ci_low'])}, {_fmt(row['ci_high'])}] | {_fmt(row['probability_of_improvement'], 2)} "
                     f"| {row['pairs']} | {row['seeds']} |")
    return lines


def robustness_table(name: str, grid) -> list[str]:
    masses, scales, values, seeds, episodes = grid
    lines = [f"**{name}**: success (%), {_seeds(seeds)} x {episodes} episodes per cell; rows mass (kg), columns scale", "",
             "| mass \\ scale | " + " | ".join(f"{s:g}x" for s in scales) + " |", "|" + "---|" * (1 + len(scales))]
    for i, mass in enumerate(masses):
        lines.append(f"| {mass:g} | " + " | ".join(_fmt(v) for v in values[i]) + " |")
    return lines


# ----- the report -----------------------------------------------------------------------------------------
def build_report(rcfg: ReportConfig) -> Path:
    """Read the runs of ``rcfg.dirs``, write every figure and ``index.md`` to the output dir, return it."""
    dirs = [rcfg.dirs] if isinstance(rcfg.dirs, (str, os.PathLike)) else list(rcfg.dirs)
    if not dirs:
        raise ReportError("dirs is empty: give dirs=[<sweep or run dir>,...]")
    runs = [load_run(path) for path in find_runs(dirs)]
    groups = group_runs(runs)
    out = Path(rcfg.out_dir) if rcfg.out_dir else Path(dirs[0]) / "report"
    out.mkdir(parents=True, exist_ok=True)
    reference = rcfg.reference or ("dexvip" if "dexvip" in groups else next(iter(groups)))
    if reference not in groups:
        raise ReportError(f"reference '{reference}' is none of the methods found: {', '.join(groups)}")
    priors = _load_priors(rcfg.priors_file or next((r.priors_path for r in runs if r.priors_path), None))
    conf, resamples, seed = float(rcfg.confidence), int(rcfg.resamples), int(rcfg.seed)

    lines = ["# dexvip report", "",
             f"{len(runs)} runs from {', '.join(str(d) for d in dirs)}; groups (method, noise) and their runs:", ""]
    lines += [f"- **{name}**: {len(g)} run{'' if len(g) == 1 else 's'} (seeds {', '.join(str(r.seed) for r in g)}), "
              f"{len(evaluated(g))} evaluated" for name, g in groups.items()]
    figures = [
        ("Training curves", plot_training_curves(groups, out / "training_curves.png"),
         "training success rate vs frames; mean over seeds, ±1 std shaded (seeds in the legend)",
         "no run has metrics.jsonl"),
        ("Metrics per method (Fig. 5)", plot_metric_bars(groups, out / "metrics.png"),
         "mean ± std over seeds (n per bar); hatched: noisy sensing and actuation",
         "no run has eval/results.json"),
    ]
    tsne_file, tsne_caption = plot_tsne(groups, reference, priors, out / "tsne.png", float(rcfg.tsne_perplexity), seed)
    figures.append(("TSNE of hand poses (Supp. C)", tsne_file, tsne_caption, tsne_caption))
    figures.append(("Robustness to object mass and scale (Supp. E.2)", plot_robustness(groups, out / "robustness.png"),
                    "success per (mass, scale) cell, mean over seeds", "no run has eval/robustness.json"))
    for title, file, caption, missing in figures:
        lines += ["", f"## {title}", ""]
        lines += [f"![{title}]({file})", "", caption] if file else [f"Not drawn: {missing}."]
    lines += ["", "## Results", ""] + summary_table(groups, conf, resamples, seed)
    lines += ["", "## Per object", ""]
    for name, group in groups.items():
        if evaluated(group):
            lines += per_object_table(name, group) + [""]
    comparisons = comparison_rows(groups, reference, conf, resamples, seed)
    lines += ["## Paired comparisons", ""]
    if comparisons:
        lines += [f"Differences {reference} − other over paired episodes (same seed rank, object and yaw; "
                  f"Functionality and Posture: episodes both grasped), bootstrap {conf:.0%} interval "
                  f"({resamples} resamples) and probability that {reference} does better on a pair (ties half).", ""]
        lines += comparison_table(comparisons, conf)
    else:
        lines.append(f"No other method evaluated under the noise of '{reference}'.")
    grids = {name: grid for name, g in groups.items() if (grid := robustness_grid(g)) is not None}
    if grids:
        lines += ["", "## Robustness", ""]
        for name, grid in grids.items():
            lines += robustness_table(name, grid) + [""]
    (out / "index.md").write_text("\n".join(lines) + "\n")
    _write_summary_csv(out / "summary.csv", groups)
    return out


def _write_summary_csv(path: Path, groups: dict[str, list[RunData]]) -> None:
    rows = []
    for runs in groups.values():
        summary = group_summary(runs)
        if not summary["seeds"]:
            continue
        row = {"method": runs[0].method, "noise": runs[0].noise, "seeds": summary["seeds"], "episodes": summary["episodes"]}
        for key, stats in summary["metrics"].items():
            row[f"{key}_mean"] = "" if not math.isfinite(stats["mean"]) else round(stats["mean"], 4)
            row[f"{key}_std"] = "" if not math.isfinite(stats["std"]) else round(stats["std"], 4)
        rows.append(row)
    if rows:
        with path.open("w", newline="") as handle:
            writer = csv.DictWriter(handle, fieldnames=list(rows[0]))
            writer.writeheader()
            writer.writerows(rows)


def run(rcfg) -> Path:
    rcfg = OmegaConf.to_object(rcfg)
    try:
        out = build_report(rcfg)
    except UserError as error:
        raise SystemExit(f"report: {error}") from None
    figures = sorted(p.name for p in out.glob("*.png"))
    print(f"report: {out / 'index.md'} ({len(figures)} figures: {', '.join(figures)})")
    return out


SCHEMAS = {"report_schema": ReportConfig}


def register_config() -> None:
    """Register the schema ``conf/report.yaml`` extends."""
    from dexvip.cli import register_schemas

    register_schemas(SCHEMAS)


def main() -> None:
    from dexvip.cli import run_hydra

    run_hydra("report", run, SCHEMAS)


if __name__ == "__main__":
    main()
