"""The report's figures: training curves, metric bars per method (Fig. 5), one figure per question of the paper
(each seed's value beside the mean), the TSNE of hand poses (Supp. C) and the robustness heatmap (Supp. E.2).
Each returns its file name, or None when the runs hold nothing to draw."""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np

from dexvip import paths
from dexvip.evaluation.metrics import METRICS
from dexvip.reporting.formatting import METRIC_TITLES, fmt, seeds_text
from dexvip.reporting.runs import RunData, evaluated, group_summary, robustness_grid

log = logging.getLogger("dexvip.report")


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib import pyplot

    return pyplot


def _draw_curves(axis, groups: dict[str, list[RunData]], names) -> int:
    """Training success (%) vs frames of each group of ``names`` on ``axis``: the mean over seeds (thick), ±1 std
    shaded and each seed (thin); the number of groups drawn."""
    drawn = 0
    for name in names:
        curves = [(np.array([r["frames"] for r in run.metrics], float),
                   np.array([100.0 * (r.get("success_rate") or 0.0) for r in run.metrics]))
                  for run in groups.get(name, []) if run.metrics]
        if not curves:
            continue
        end = min(frames[-1] for frames, _ in curves)
        grid = np.unique(np.concatenate([frames[frames <= end] for frames, _ in curves]))
        values = np.stack([np.interp(grid, frames, success) for frames, success in curves])
        mean = values.mean(axis=0)
        line, = axis.plot(grid, mean, linewidth=2, label=f"{name} ({seeds_text(len(curves))})")
        if len(curves) > 1:
            std = values.std(axis=0, ddof=1)
            axis.fill_between(grid, mean - std, mean + std, color=line.get_color(), alpha=0.2)
            for frames, success in curves:
                axis.plot(frames, success, color=line.get_color(), linewidth=0.6, alpha=0.6)
        drawn += 1
    axis.set_xlabel("frames (agent steps)")
    axis.set_ylabel("training success rate (%)")
    axis.grid(alpha=0.3)
    return drawn


def plot_training_curves(groups: dict[str, list[RunData]], path: Path) -> str | None:
    """Success rate (%) vs frames per group: mean over seeds, ±1 std shaded, each seed thin. ``None`` if no run
    has metrics."""
    plt = _pyplot()
    figure, axis = plt.subplots(figsize=(7, 4.5))
    if not _draw_curves(axis, groups, groups):
        plt.close(figure)
        return None
    axis.set_title("Training curves (mean over seeds, ±1 std shaded, each seed thin)")
    axis.legend(fontsize=8)
    axis.grid(alpha=0.3)
    figure.tight_layout()
    figure.savefig(path, dpi=110)
    plt.close(figure)
    return path.name


def plot_metric_bars(groups: dict[str, list[RunData]], path: Path) -> str | None:
    """The four metrics per method and variant (mean ± std over seeds); noisy groups hatched beside the clean one."""
    summaries = {(runs[0].setting, runs[0].noise_label): group_summary(runs) for runs in groups.values()
                 if evaluated(runs)}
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


def seed_values(runs: list[RunData], metric: str) -> list[float]:
    """Each evaluated seed's value of ``metric`` (0–100), those with none (no grasp: no Posture) left out."""
    values = [r.results["overall"][metric] for r in evaluated(runs)]
    return [float(v) for v in values if v is not None and np.isfinite(v)]


def plot_seed_values(groups: dict[str, list[RunData]], names, metric: str, path: Path, title: str) -> str | None:
    """Each seed's ``metric`` of the groups ``names`` (dots), with the mean over seeds (a bar): one question's
    figure. ``None`` unless two of the groups have a value."""
    present = [(name, values) for name in names if (values := seed_values(groups.get(name, []), metric))]
    if len(present) < 2:
        return None
    plt = _pyplot()
    figure, axis = plt.subplots(figsize=(1.8 * len(present) + 2.5, 4.2))
    for i, (_, values) in enumerate(present):
        axis.bar(i, np.mean(values), 0.6, color=plt.get_cmap("tab10")(i % 10), alpha=0.35, edgecolor="black",
                 linewidth=0.5)
        axis.scatter(i + np.linspace(-0.15, 0.15, len(values)), values, color="black", s=18, zorder=3)
        axis.text(i, 101, f"{np.mean(values):.1f} ({seeds_text(len(values))})", ha="center", va="bottom", fontsize=7)
    axis.set_xticks(range(len(present)))
    axis.set_xticklabels([name for name, _ in present], rotation=15, ha="right", fontsize=8)
    axis.set_ylim(0, 110)
    axis.set_ylabel(f"{METRIC_TITLES[metric]} (%): each seed, bar the mean")
    axis.set_title(title, fontsize=9)
    axis.grid(axis="y", alpha=0.3)
    figure.tight_layout()
    figure.savefig(path, dpi=110)
    plt.close(figure)
    return path.name


def plot_learning_speed(groups: dict[str, list[RunData]], reference: str, baseline: str, level: float | None,
                        path: Path) -> str | None:
    """The speed-of-learning question's figure: ``reference``'s and ``baseline``'s training curves (mean and each
    seed) and, dashed, ``baseline``'s final training success ``level`` (%) that the question asks about."""
    plt = _pyplot()
    figure, axis = plt.subplots(figsize=(7, 4.2))
    if _draw_curves(axis, groups, [reference, baseline]) < 2:
        plt.close(figure)
        return None
    if level is not None:
        axis.axhline(level, color="black", linestyle="--", linewidth=1, label=f"{baseline}'s final ({level:.1f}%)")
    axis.set_title(f"Speed of learning: {reference} against {baseline}", fontsize=9)
    axis.legend(fontsize=8)
    figure.tight_layout()
    figure.savefig(path, dpi=110)
    plt.close(figure)
    return path.name


def tsne_priors(path: str | None):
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
                axis.text(j, i, fmt(values[i, j], 0), ha="center", va="center", fontsize=8,
                          color="white" if not np.isfinite(values[i, j]) or values[i, j] < 60 else "black")
        axis.set_xticks(range(len(scales)))
        axis.set_xticklabels([f"{s:g}x" for s in scales])
        axis.set_yticks(range(len(masses)))
        axis.set_yticklabels([f"{m:g}" for m in masses])
        axis.set_xlabel("object scale")
        axis.set_ylabel("object mass (kg)")
        axis.set_title(f"{name}\n{seeds_text(seeds)} x {episodes} episodes per cell", fontsize=9)
    figure.colorbar(image, ax=axes[0].tolist(), label="success (%)")
    figure.suptitle("Robustness to object mass and scale")
    figure.savefig(path, dpi=110)
    plt.close(figure)
    return path.name
