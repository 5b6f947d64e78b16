"""Figures and tables from run and sweep dirs: ``python -m dexvip.report dirs=[<sweep or run>,...]``.

A run dir holds ``metrics.jsonl`` (training) and/or ``eval/`` (``python -m dexvip.evaluate``); a sweep dir holds
runs at any depth. Runs group by method, reward and noise (from ``eval/results.json``, else
``.hydra/config.yaml``): a run whose reward is not its method's own is a variant, its own group
(``dexvip (reward aff_touch)``); the runs of a group are its seeds. Written to ``out_dir`` (default
``<first dir>/report``), described by ``README.md``:

- ``training_curves.png``: training success rate vs frames, one line per group (mean over seeds, ±1 std shaded);
- ``metrics.png``: the four metrics per method, mean ± std over seeds, noisy runs hatched beside clean ones
  (the paper's Fig. 5);
- ``tsne.png``: TSNE of the priors' human hand poses and of the robot's final hand poses (successful grasps of
  the reference method) with the priors' target poses (Supp. C);
- ``robustness.png``: success over object mass × scale per group (Supp. E.2);
- ``README.md``: first the summary table of mean ± std over seeds, ending with the line
  ``dexvip_vs_graff posture=<p> success=<p>`` (paired probabilities of improvement), then the paper's questions
  answered from the data (Posture, Success, speed of learning, Functionality), those figures, bootstrap
  confidence intervals over episodes, per-object results, paired comparisons of the reference method with the
  others (bootstrap interval of the mean paired difference and probability of improvement, TorchRL's
  ``paired_comparison``), each number with its seeds and episodes; the scripted oracle's results if
  ``oracle_results`` names them; last the command line and the runs' code versions;
- ``summary.csv``: mean and std over seeds of every metric per group.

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
import shlex
from collections import Counter
from collections.abc import Sequence
from pathlib import Path
from typing import Any, Optional

import numpy as np
from omegaconf import MISSING, OmegaConf
from omegaconf.errors import OmegaConfBaseException

from dexvip import paths
from dexvip.errors import UserError
from dexvip.logs import read_metrics
from dexvip.metrics import METRICS, aggregate_summaries, bootstrap_interval, mean_std, paired_difference

log = logging.getLogger("dexvip.report")

METRIC_TITLES = {"success": "Success", "stability": "Stability", "functionality": "Functionality", "posture": "Posture"}
EPISODE_COLUMNS = {"success": "success", "stability": "stable", "functionality": "functional", "posture": "posture"}
BASELINE = "graff"  # the method the summary line and the questions compare the reference with
AFFORDANCE_METHODS = ("dexvip", "graff")  # rewarded for touching the affordance region
CONTROLS = ("com", "noprior")  # no affordance reward: what the affordance methods' Functionality is held against
LEARNING_WINDOW = 100_000  # frames over which the speed-of-learning answer averages the training success


class ReportError(UserError):
    """Bad input to the report (no runs found, unreadable file); the message is one line."""


@dataclasses.dataclass
class ReportConfig:
    """Schema of ``conf/report.yaml``."""

    dirs: Any = dataclasses.field(default_factory=list)
    out_dir: Optional[str] = None
    reference: Optional[str] = None
    priors_file: Optional[str] = None
    oracle_results: Optional[str] = None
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
    reward: str | None  # the reward the run trained with; None for older runs, which do not record it
    method_reward: str | None  # the reward its method is defined with (``method.reward``)
    noise: str
    seed: int
    metrics: list[dict]
    results: dict | None
    episodes: list[dict] | None
    robustness: dict | None
    poses: dict | None
    priors_path: str | None
    code_version: str | None  # ``summary.json``'s, written when training ends

    @property
    def variant_reward(self) -> str | None:
        """The reward if the run replaced its method's own (a variant of the method), else None."""
        known = self.reward is not None and self.method_reward is not None
        return self.reward if known and self.reward != self.method_reward else None

    @property
    def setting(self) -> str:
        """The group name without the noise: what the bars of one colour share in ``metrics.png``."""
        return group_name(self.method, "none", self.variant_reward)

    @property
    def group(self) -> str:
        return group_name(self.method, self.noise, self.variant_reward)


def group_name(method: str, noise: str, variant_reward: str | None = None) -> str:
    """``dexvip``, ``dexvip (noise heavy)``, ``dexvip (reward aff_touch)``, ``dexvip (reward aff_touch, noise heavy)``."""
    details = ([f"reward {variant_reward}"] if variant_reward else []) + \
        ([] if noise in ("none", "") else [f"noise {noise}"])
    return f"{method} ({', '.join(details)})" if details else method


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


def _select(cfg, key: str):
    """``cfg``'s value at ``key``; None without a config, without the key (older runs) or for an unresolvable
    interpolation."""
    if cfg is None:
        return None
    try:
        return OmegaConf.select(cfg, key)
    except OmegaConfBaseException:
        return None


def load_run(path: Path) -> RunData:
    results = _read_json(path / "eval" / "results.json")
    hydra_cfg = path / ".hydra" / "config.yaml"
    cfg = OmegaConf.load(hydra_cfg) if hydra_cfg.is_file() else None
    if results is not None:
        info = results["run"]
        method, noise, seed = info["method"], info["noise"], int(info["seed"])
    elif cfg is not None:
        info = {}
        method, noise, seed = cfg.method.name, cfg.noise.name, int(cfg.seed)
    else:
        raise ReportError(f"{path}: neither eval/results.json nor .hydra/config.yaml says which method this run is")
    summary = _read_json(path / "summary.json") or {}
    metrics_path = path / "metrics.jsonl"
    return RunData(
        path=path, method=method, noise=noise, seed=seed,
        reward=info.get("reward") or _select(cfg, "reward.name"),
        method_reward=info.get("method_reward") or _select(cfg, "method.reward"),
        metrics=read_metrics(metrics_path) if metrics_path.is_file() else [],
        results=results, episodes=_read_episodes(path / "eval" / "episodes.csv"),
        robustness=_read_json(path / "eval" / "robustness.json"), poses=_read_poses(path / "eval" / "final_poses.npz"),
        priors_path=info.get("priors") or _select(cfg, "priors.path"),
        code_version=summary.get("run", {}).get("code_version"),
    )


def group_runs(runs: Sequence[RunData]) -> dict[str, list[RunData]]:
    groups: dict[str, list[RunData]] = {}
    """Runs by group name, a method's own reward before its variants and noise-free before noisy; seeds in order."""
    for run in sorted(runs, key=lambda r: (r.method, r.variant_reward is not None, r.variant_reward or "",
                                           r.noise != "none", r.noise, r.seed)):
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
    """The four metrics per method and variant (mean ± std over seeds); noisy groups hatched beside the clean one."""
    summaries = {(runs[0].setting, runs[0].noise): group_summary(runs) for runs in groups.values() if evaluated(runs)}
    if not summaries:
        return None
    plt = _pyplot()
    methods = list(dict.fromkeys(setting for setting, _ in summaries))
    noises = list(dict.fromkeys(noise for _, noise in summaries))
    noises.sort(key=lambda n: (n != "none", n))
    width = 0.8 / len(noises)
    colours = {m: plt.get_cmap("tab10")(i % 10) for i, m in enumerate(methods)}
    figure, axes = plt.subplots(1, len(METRICS), figsize=(3.2 * len(METRICS) + 1, 4.2), sharey=True)
    for axis, metric in zip(axes, METRICS):
        for j, noise in enumerate(noises):
            for i, method in enumerate(methods):
                entry = summaries.get((method, noise))
                if entry is None:
                    continue
                stats = entry["metrics"][metric]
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

    try:
        from dexvip.priors import load_priors

        return load_priors(paths.resolve_in_repo(path))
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
        cells = [_mean_std_text([r.results["overall"][m] for r in evaluated(runs)]) for m in METRICS]
        lines.append(f"| {name} | {summary['seeds']} | {summary['episodes']} | " + " | ".join(cells)
                     + f" | {_fmt(stats['lift_rate']['mean'])} | {_fmt(stats['episode_reward']['mean'], 2)} |")
    return lines + [last_line]


def interval_table(groups: dict[str, list[RunData]], confidence: float, resamples: int, seed: int) -> list[str]:
    """Bootstrap intervals of the mean over all episodes of each evaluated group (seeds pooled)."""
    lines = [f"Bootstrap {confidence:.0%} intervals of the mean over all episodes of a method (seeds pooled; "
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


def compare_groups(first: Sequence[RunData], second: Sequence[RunData], metric: str, confidence: float,
                   resamples: int, seed: int) -> dict:
    """``paired_difference`` of ``first`` − ``second`` on ``metric`` over their paired episodes, with the number of
    seed pairs behind it."""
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


def _probability(row: dict | None) -> str:
    """A row's probability of improvement with two decimals; ``n/a`` without a row or without pairs."""
    value = math.nan if row is None else row["probability_of_improvement"]
    return f"{value:.2f}" if math.isfinite(value) else "n/a"


def headline(rows: Sequence[dict], reference: str, other: str = BASELINE) -> str:
    """``<reference>_vs_<other> posture=<p> success=<p>``: the probabilities of improvement of the paired
    comparison on Posture and Success, ``n/a`` where there is none (a group missing or not evaluated)."""
    return (f"{reference}_vs_{other} posture={_probability(find_row(rows, other, 'posture'))} "
            f"success={_probability(find_row(rows, other, 'success'))}")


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


# ----- the paper's questions ------------------------------------------------------------------------------
def _unavailable(groups: dict[str, list[RunData]], *names: str) -> str | None:
    """``n/a (no graff runs)`` or ``n/a (graff not evaluated)`` for the first of ``names`` that has no evaluated
    runs; None if all have."""
    for name in names:
        if name not in groups:
            return f"n/a (no {name} runs)"
        if not evaluated(groups[name]):
            return f"n/a ({name} not evaluated)"
    return None


def _no_comparison(groups: dict[str, list[RunData]], reference: str, other: str) -> str:
    """Why ``comparison_rows`` holds no comparison of ``reference`` with ``other``."""
    return _unavailable(groups, reference, other) or f"n/a ({other} not evaluated under the noise of {reference})"


def _seed_mean_text(runs: Sequence[RunData], metric: str) -> str:
    """Mean ± std over the evaluated seeds of ``metric`` (%), with the seeds."""
    with_eval = evaluated(runs)
    return f"{_mean_std_text([r.results['overall'][metric] for r in with_eval])} ({_seeds(len(with_eval))})"


def _frames(frames: int) -> str:
    return f"{frames / 1e6:g}M" if frames >= 1_000_000 else f"{frames / 1e3:g}k"


def posture_answer(groups: dict[str, list[RunData]], rows: Sequence[dict], reference: str) -> str:
    """P(improvement) and mean paired Posture difference (with its interval) of ``reference`` over graff and
    noprior: does the hand-pose prior make the grasps more human-like?"""
    parts = []
    for other in (BASELINE, "noprior"):
        row = find_row(rows, other, "posture")
        parts.append(f"{reference} vs {other}: " + (_no_comparison(groups, reference, other) if row is None else
                                        f"P(improvement) {_probability(row)}, mean paired difference "
                                        f"{_fmt(row['difference'])} [{_fmt(row['ci_low'])}, {_fmt(row['ci_high'])}] "
                                        f"({row['pairs']} pairs, {_seeds(row['seeds'])})"))
    return "**Posture**: " + "; ".join(parts)


def success_answer(groups: dict[str, list[RunData]], rows: Sequence[dict], reference: str) -> str:
    """Mean success (± std over seeds) of ``reference`` and graff, and the paired P(improvement)."""
    row = find_row(rows, BASELINE, "success")
    if row is None:
        return f"**Success** of {reference} vs {BASELINE}: {_no_comparison(groups, reference, BASELINE)}"
    return (f"**Success** (mean ± std over seeds): {reference} {_seed_mean_text(groups[reference], 'success')} vs "
            f"{BASELINE} {_seed_mean_text(groups[BASELINE], 'success')}; paired P(improvement) {_probability(row)} "
            f"({row['pairs']} pairs, {_seeds(row['seeds'])})")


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
    title = f"**Speed of learning** (training success, mean over seeds per {_frames(window)}-frame window)"
    curves = {}
    for name in (reference, BASELINE):
        if name not in groups:
            return f"{title}: n/a (no {name} runs)"
        curves[name] = learning_curve(groups[name], window)
        if not curves[name]:
            return f"{title}: n/a (no {name} run has metrics.jsonl)"
    level_end, level = curves[BASELINE][-1]
    if level <= 0.0:
        return (f"{title}: n/a ({BASELINE}'s final training success, its window ending at {_frames(level_end)}, is "
                f"0.0%: there is nothing to reach)")
    reached = {name: frames_to_reach(curve, level) for name, curve in curves.items()}
    seeds = {name: _seeds(sum(1 for r in groups[name] if r.metrics)) for name in curves}
    text = f"{title}: {BASELINE}'s final {level:.1f}% (its window ending at {_frames(level_end)}) is reached by " + \
        ", ".join(f"{name} ({seeds[name]}) at {_frames(reached[name])} frames" if reached[name] is not None
                  else f"{name} ({seeds[name]}): not reached (by {_frames(curves[name][-1][0])})" for name in curves)
    if reached[reference] is None:
        return f"{text}; ratio n/a"
    return (f"{text}; ratio {reached[reference] / reached[BASELINE]:.2f} ({reference}'s frames / {BASELINE}'s, "
            f"below 1: faster; the paper: 0.8)")


def functionality_table(groups: dict[str, list[RunData]], confidence: float, resamples: int, seed: int) -> list[str]:
    """Mean Functionality (± std over seeds) of the affordance methods and the controls, and the paired
    P(improvement) of each affordance method over each control: does rewarding the affordance region make
    functional grasps?"""
    lines = ["| Functionality | mean ± std over seeds | " + " | ".join(f"P(improvement) over {c}" for c in CONTROLS)
             + " |", "|" + "---|" * (2 + len(CONTROLS))]
    for name in AFFORDANCE_METHODS + CONTROLS:
        cells = [_unavailable(groups, name) or _seed_mean_text(groups[name], "functionality")]
        for control in CONTROLS:
            if name not in AFFORDANCE_METHODS:
                cells.append("")
            elif (missing := _unavailable(groups, name, control)) is not None:
                cells.append(missing)
            else:
                row = compare_groups(groups[name], groups[control], "functionality", confidence, resamples, seed)
                cells.append(f"{_probability(row)} ({row['pairs']} pairs, {_seeds(row['seeds'])})")
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    return lines


def questions(groups: dict[str, list[RunData]], rows: Sequence[dict], reference: str, confidence: float,
              resamples: int, seed: int) -> list[str]:
    """The paper's claims answered from these runs: Posture, Success, speed of learning, Functionality."""
    return [f"Paired comparisons over episodes of the same seed rank, object and yaw (Functionality and Posture: the "
            f"episodes both grasped); P(improvement): the share of pairs the first does better on (ties half); "
            f"bootstrap {confidence:.0%} intervals.", "",
            f"- {posture_answer(groups, rows, reference)}",
            f"- {success_answer(groups, rows, reference)}",
            f"- {speed_answer(groups, reference)}",
            "- **Functionality** of the affordance methods and the controls:", ""] + \
        functionality_table(groups, confidence, resamples, seed)


# ----- the oracle and the provenance ----------------------------------------------------------------------
ORACLE_BESIDE = Path("oracle") / "results.json"


def load_oracle(path: str | os.PathLike) -> dict:
    """An oracle evaluation's ``results.json`` (``write_evaluation``'s format)."""
    file = Path(path)
    if not file.is_file():
        raise ReportError(f"oracle_results: no such file {file}")
    oracle = _read_json(file)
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
        lines.append(f"| {name} | {stats['episodes']} | " + " | ".join(_fmt(stats.get(m)) for m in METRICS) + " |")
    return lines


def oracle_section(path: str, oracle: dict, runs: Sequence[RunData]) -> list[str]:
    objects = list(dict.fromkeys(obj for r in evaluated(runs) for obj in r.results["per_object"]))
    shared = sum(name in oracle["per_object"] for name in objects)
    first = (f"first the objects of this report's runs ({shared} of their {len(objects)})" if shared
             else "none of them an object of this report's runs")
    return [f"`{path}`: the scripted oracle evaluated as a policy (`python -m dexvip.evaluation.oracle`). It grasps at "
            f"the affordance region by construction: its Functionality and Posture (over its successful grasps) are "
            f"what this project's thresholds give such grasps. Per object, {first}:", ""] + oracle_table(oracle, objects)


def command_line(rcfg: ReportConfig, dirs: Sequence, out: Path) -> str:
    """The command that writes this report again: its dirs and out_dir, and the options that differ from
    ``conf/report.yaml``'s."""
    defaults = OmegaConf.load(paths.conf_dir() / "report.yaml")
    overrides = [f"dirs=[{','.join(str(d) for d in dirs)}]", f"out_dir={out}"]
    overrides += [f"{key}={value}" for key in ("reference", "priors_file", "oracle_results", "confidence", "resamples",
                                               "seed", "tsne_perplexity") if (value := getattr(rcfg, key)) != defaults[key]]
    return "python -m dexvip.report " + " ".join(shlex.quote(o) for o in overrides)


def code_versions(runs: Sequence[RunData]) -> list[str]:
    """One line per distinct code version of the runs (``unknown``: no ``summary.json`` or an older one), with its
    number of runs, the most frequent first."""
    counts = Counter(r.code_version or "unknown" for r in runs)
    return [f"- `{version}`: {n} run{'' if n == 1 else 's'}" for version, n in counts.most_common()]


# ----- the report -----------------------------------------------------------------------------------------
def figure_sections(groups: dict[str, list[RunData]], reference: str, priors, out: Path, perplexity: float,
                    seed: int) -> list[str]:
    """Draw the figures into ``out``; their sections, or why one is not drawn."""
    figures = [
        ("Training curves", plot_training_curves(groups, out / "training_curves.png"),
         "training success rate vs frames; mean over seeds, ±1 std shaded (seeds in the legend)",
         "no run has metrics.jsonl"),
        ("Metrics per method (Fig. 5)", plot_metric_bars(groups, out / "metrics.png"),
         "mean ± std over seeds (n per bar); hatched: noisy sensing and actuation",
         "no run has eval/results.json"),
    ]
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
    if not dirs:
        raise ReportError("dirs is empty: give dirs=[<sweep or run dir>,...]")
    runs = [load_run(path) for path in find_runs(dirs)]
    groups = group_runs(runs)
    reference = rcfg.reference or ("dexvip" if "dexvip" in groups else next(iter(groups)))
    if reference not in groups:
        raise ReportError(f"reference '{reference}' is none of the methods found: {', '.join(groups)}")
    out = Path(rcfg.out_dir) if rcfg.out_dir else Path(dirs[0]) / "report"
    # An oracle evaluation kept beside the report is its reference unless another is named.
    oracle_path = rcfg.oracle_results or (str(out / ORACLE_BESIDE) if (out / ORACLE_BESIDE).is_file() else None)
    oracle = load_oracle(oracle_path) if oracle_path else None
    out.mkdir(parents=True, exist_ok=True)
    priors = _load_priors(rcfg.priors_file or next((r.priors_path for r in runs if r.priors_path), None))
    conf, resamples, seed = float(rcfg.confidence), int(rcfg.resamples), int(rcfg.seed)
    comparisons = comparison_rows(groups, reference, conf, resamples, seed)

    lines = ["# dexvip report", "", f"{len(runs)} runs from {', '.join(str(d) for d in dirs)}; reference method "
             f"{reference}.", "", "## Summary", "",
             f"Mean ± std over the evaluated seeds of each group (episode reward: the mean return of an evaluation "
             f"episode). Last line: the probability that {reference} does better than {BASELINE} on a paired episode "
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
        lines += ["", "## Robustness"]
        for name, grid in grids.items():
            lines += [""] + robustness_table(name, grid)
    if oracle is not None:
        lines += ["", "## The scripted oracle (reference for Functionality and Posture)", ""]
        lines += oracle_section(oracle_path, oracle, runs)
    lines += ["", "## Reproduce", "", "```bash", command_line(rcfg, dirs, out), "```", "",
              "Code versions of the runs (`summary.json`, written when training ends; `-dirty`: files differed "
              "from the commit):", ""] + code_versions(runs)
    (out / "README.md").write_text("\n".join(lines) + "\n")
    _write_summary_csv(out / "summary.csv", groups)
    return out


def _write_summary_csv(path: Path, groups: dict[str, list[RunData]]) -> None:
    rows = []
    for runs in groups.values():
        summary = group_summary(runs)
        if not summary["seeds"]:
            continue
        row = {"method": runs[0].method, "reward": runs[0].reward or "", "noise": runs[0].noise,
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


def run(rcfg) -> Path:
    rcfg = OmegaConf.to_object(rcfg)
    try:
        out = build_report(rcfg)
    except UserError as error:
        raise SystemExit(f"report: {error}") from None
    figures = sorted(p.name for p in out.glob("*.png"))
    print(f"report: {out / 'README.md'} ({len(figures)} figures: {', '.join(figures)})")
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
