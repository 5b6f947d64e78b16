"""Reading run dirs: what each holds (training metrics, evaluation results, episodes, poses, robustness grid),
and grouping them by method, variant reward and noise; a group's runs are its seeds."""

from __future__ import annotations

import csv
import dataclasses
import json
import os
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from omegaconf import OmegaConf
from omegaconf.errors import OmegaConfBaseException

from dexvip.errors import UserError
from dexvip.evaluation.metrics import aggregate_summaries
from dexvip.evaluation.writers import UNSEEN_DIR_PREFIX
from dexvip.training.records import read_metrics

EPISODE_COLUMNS = {"success": "success", "stability": "stable", "functionality": "functional", "posture": "posture"}


class ReportError(UserError):
    """Bad input to the report (no runs found, unreadable file); the message is one line."""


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
    overrides: list[str] | None  # the training command line's (``.hydra/overrides.yaml``)
    # How the noise started in training (``noise_schedule.name``); None for runs that do not record it.
    noise_schedule: str | None = None
    # Evaluations on objects the run never trained on (``python -m dexvip.evaluate objects=<set>``, in
    # ``<run>/eval-<set>``): each set's name and a copy of this run holding that evaluation as its results.
    unseen: dict[str, RunData] = dataclasses.field(default_factory=dict)

    @property
    def variant_reward(self) -> str | None:
        """The reward if the run replaced its method's own (a variant of the method), else None."""
        known = self.reward is not None and self.method_reward is not None
        return self.reward if known and self.reward != self.method_reward else None

    @property
    def noise_label(self) -> str:
        """The noise as the group name gives it (``heavy``, ``heavy, schedule <name>``), ``none`` without."""
        return noise_label(self.noise, self.noise_schedule) or "none"

    @property
    def setting(self) -> str:
        """The group name without the noise: what the bars of one colour share in ``metrics.png``."""
        return group_name(self.method, "none", self.variant_reward)

    @property
    def group(self) -> str:
        return group_name(self.method, self.noise, self.variant_reward, self.noise_schedule)


def noise_label(noise: str, noise_schedule: str | None) -> str | None:
    """``heavy``; a noise that did not start at the first frame (a ``noise_schedule`` other than the paper's
    ``full``) names its schedule: ``heavy, schedule success_every_object_deadline``. None without noise."""
    if noise in ("none", ""):
        return None
    return noise + (f", schedule {noise_schedule}" if noise_schedule not in (None, "full") else "")


def group_name(method: str, noise: str, variant_reward: str | None = None, noise_schedule: str | None = None) -> str:
    """``dexvip``, ``dexvip (noise heavy)``, ``dexvip (reward aff_touch)``, ``dexvip (reward aff_touch, noise heavy)``,
    ``dexvip (noise heavy, schedule success_every_object_deadline)`` (:func:`noise_label`)."""
    label = noise_label(noise, noise_schedule)
    details = ([f"reward {variant_reward}"] if variant_reward else []) + ([f"noise {label}"] if label else [])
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


def read_json(path: Path) -> dict | None:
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


def _read_overrides(path: Path) -> list[str] | None:
    if not path.is_file():
        return None
    try:
        return [str(o) for o in OmegaConf.load(path)]
    except (OSError, OmegaConfBaseException) as error:
        raise ReportError(f"{path}: not a list of overrides ({error})") from None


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
    results = read_json(path / "eval" / "results.json")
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
    summary = read_json(path / "summary.json") or {}
    metrics_path = path / "metrics.jsonl"
    run = RunData(
        path=path, method=method, noise=noise, seed=seed,
        reward=info.get("reward") or _select(cfg, "reward.name"),
        method_reward=info.get("method_reward") or _select(cfg, "method.reward"),
        metrics=read_metrics(metrics_path) if metrics_path.is_file() else [],
        results=results, episodes=_read_episodes(path / "eval" / "episodes.csv"),
        robustness=read_json(path / "eval" / "robustness.json"), poses=_read_poses(path / "eval" / "final_poses.npz"),
        priors_path=info.get("priors") or _select(cfg, "priors.path"),
        code_version=summary.get("run", {}).get("code_version"),
        overrides=_read_overrides(path / ".hydra" / "overrides.yaml"),
        noise_schedule=info.get("noise_schedule") or _select(cfg, "noise_schedule.name"),
    )
    for unseen_dir in sorted(path.glob(UNSEEN_DIR_PREFIX + "*/results.json")):
        held_out = unseen_dir.parent
        run.unseen[held_out.name[len(UNSEEN_DIR_PREFIX):]] = dataclasses.replace(
            run, results=read_json(unseen_dir), episodes=_read_episodes(held_out / "episodes.csv"), robustness=None,
            poses=None, unseen={})
    return run


def group_runs(runs: Sequence[RunData]) -> dict[str, list[RunData]]:
    """Runs by group name, a method's own reward before its variants and noise-free before noisy; seeds in order."""
    groups: dict[str, list[RunData]] = {}
    for run in sorted(runs, key=lambda r: (r.method, r.variant_reward is not None, r.variant_reward or "",
                                           r.noise != "none", r.noise, r.seed)):
        groups.setdefault(run.group, []).append(run)
    return groups


def episode_value(row: dict, metric: str) -> float | None:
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
            if (v := episode_value(row, metric)) is not None]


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
