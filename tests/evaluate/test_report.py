"""``python -m dexvip.report`` on a synthetic sweep (written by the evaluation's own writers) plus one real run."""

from __future__ import annotations

import json
import math
import re

import numpy as np
import pytest
from hydra import compose, initialize_config_dir
from omegaconf import OmegaConf
from PIL import Image

from dexvip import paths
from dexvip.evaluation.protocol import EpisodeSpec
from dexvip.evaluation.rollout import EpisodeRecord, Evaluation
from dexvip.evaluation.writers import write_evaluation, write_robustness
from dexvip.metrics import EpisodeResult, Protocol, summarize
from dexvip.report import register_config, run

PROTOCOL = Protocol(200, 50, 1.0, 50, 0.03, 45.0)
OBJECTS = ("mug_standin", "cup_standin")  # the smoke run's object first
EPISODES = 6
FIGURES = ("training_curves.png", "metrics.png", "tsne.png", "robustness.png")


def report_config(*overrides: str):
    register_config()
    with initialize_config_dir(config_dir=str(paths.conf_dir()), version_base="1.3"):
        return compose("report", overrides=list(overrides))


def episode(name: str, success: bool, stable: bool, posture: float, rng) -> EpisodeResult:
    return EpisodeResult(
        object_name=name, success=success, stable=stable, functional=True if success else None,
        posture=posture if success else None, hand_affordance_distance=0.02, posture_error_deg=45 - posture * 0.45,
        lifted=success, reward=float(rng.normal()), diverged=False, grasped_steps=120 if success else 0,
    )


def write_run(root, method: str, noise: str, seed: int, success_rate: float, posture: float):
    """A run dir as training and ``python -m dexvip.evaluate`` leave it, with made-up numbers."""
    rng = np.random.default_rng(seed)
    run_dir = root / f"{method}-{noise}-{seed}"
    (run_dir / ".hydra").mkdir(parents=True)
    (run_dir / ".hydra" / "config.yaml").write_text(
        OmegaConf.to_yaml({"method": {"name": method}, "noise": {"name": noise}, "seed": seed}))
    with (run_dir / "metrics.jsonl").open("w") as handle:
        for k in range(1, 6):
            handle.write(json.dumps({"frames": 1000 * k + seed, "success_rate": success_rate * k / 5}) + "\n")
    records = []
    for index, name in enumerate(OBJECTS):
        for k in range(EPISODES):
            success = k < round(success_rate * EPISODES)
            spec = EpisodeSpec(index, name, k, math.pi * k / (EPISODES - 1))
            joints = rng.normal(scale=0.1, size=30) + index
            records.append(EpisodeRecord(spec, episode(name, success, success and k % 2 == 0, posture, rng), joints))
    info = {"method": method, "noise": noise, "seed": seed, "priors": None}
    write_evaluation(run_dir / "eval", Evaluation(records, 10.0, 4, 1, PROTOCOL), info)
    cells = [{"mass": m, "scale": s, "overall": summarize([r.result for r in records]), "per_object": {}}
             for m in (0.5, 1.0, 1.5) for s in (0.8, 1.2)]
    write_robustness(run_dir / "eval", {"masses": [0.5, 1.0, 1.5], "scales": [0.8, 1.2], "episodes_per_object": EPISODES,
                                        "cells": cells}, info)
    return run_dir


def write_priors_file(path) -> str | None:
    try:
        from dexvip.priors.priors_file import ObjectPrior, Priors, write_priors
    except ImportError:
        return None
    rng = np.random.default_rng(0)
    objects = {
        name: ObjectPrior(name=name, target_pose=np.full(30, 0.1 * i), human_keypoints=rng.normal(size=(21, 3)),
                          num_poses=5, k=2, silhouette=0.5, cluster_sizes=(3, 2), outliers=0,
                          medoid_source={"source": "synthetic", "frame": 0, "confidence": 1.0}, sources=())
        for i, name in enumerate(("mug", "cup", "apple", "bowl"))
    }
    write_priors(Priors(objects=objects, build={}, skipped={}), path)
    return str(path)


@pytest.fixture
def sweep(tmp_path, evaluated, trained):
    """dexvip and touch, 2 seeds each, noise-free; dexvip under heavy noise, 2 seeds; plus the real smoke run."""
    root = tmp_path / "sweep"
    for seed in (0, 1):
        write_run(root, "dexvip", "none", seed, success_rate=1.0, posture=70.0)
        write_run(root, "touch", "none", seed, success_rate=0.0, posture=0.0)
        write_run(root, "dexvip", "heavy", seed, success_rate=0.5, posture=60.0)
    return root, trained.run_dir


def test_report_builds_every_figure_and_the_tables(sweep, tmp_path, capsys):
    root, real_run = sweep
    priors = write_priors_file(tmp_path / "priors.json")
    out = tmp_path / "report"
    overrides = [f"dirs=[{root},{real_run}]", f"out_dir={out}"] + ([f"priors_file={priors}"] if priors else [])
    run(report_config(*overrides))
    assert "4 figures" in capsys.readouterr().out
    for name in FIGURES:
        with Image.open(out / name) as image:
            assert image.width > 300 and image.height > 200, name
    index = (out / "index.md").read_text()
    for name in FIGURES:
        assert f"({name})" in index
    assert "| dexvip | 2 | 24 |" in index and "| dexvip (noise heavy) | 2 | 24 |" in index
    assert "| graff | 1 | 2 |" in index  # the real smoke run, evaluated on 2 episodes
    # dexvip grasps every episode, touch none: the paired success difference is 100 on all 24 pairs, 2 seeds.
    assert "| touch | Success | 100.0 [100.0, 100.0] | 1.00 | 24 | 2 |" in index
    # Functionality pairs only episodes both methods grasped: none here.
    assert "| touch | Functionality | – [–, –] | – | 0 | 2 |" in index
    # Comparisons stay within one noise setting.
    assert "| dexvip (noise heavy) | Success |" not in index
    assert "| mug_standin | 12 |" in index and "| cup_standin | 12 |" in index
    # The real run ran 2 mug episodes, at 0 and 180 degrees: they pair with dexvip's episodes at those yaws.
    assert re.search(r"^\| graff \| Success \| .* \| 2 \| 1 \|$", index, re.MULTILINE)
    assert "2 seeds x 12 episodes per cell" in index
    if priors:
        assert "4 objects' consensus human poses" in index
    summary = (out / "summary.csv").read_text().splitlines()
    assert summary[0].startswith("method,noise,seeds,episodes,success_mean,success_std")
    assert any(line.startswith("dexvip,none,2,24,100.0,0.0") for line in summary)


def test_report_of_an_empty_sweep_exits_with_one_line(tmp_path):
    with pytest.raises(SystemExit) as exit_info:
        run(report_config(f"dirs=[{tmp_path}]"))
    text = str(exit_info.value.code)
    assert text.startswith("report: no run found in") and "\n" not in text
