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
from dexvip.reporting.build import build_report
from dexvip.reporting.cli import register_config, run
from dexvip.reporting.questions import frames_to_reach, learning_curve, speed_answer
from dexvip.reporting.runs import group_name, group_runs, load_run

PROTOCOL = Protocol(200, 50, 1.0, 50, 0.03, 45.0)
OBJECTS = ("mug_standin", "cup_standin")  # the smoke run's object first
EPISODES = 6
FIGURES = ("training_curves.png", "metrics.png", "tsne.png", "robustness.png")


def report_config(*overrides: str):
    register_config()
    with initialize_config_dir(config_dir=str(paths.conf_dir()), version_base="1.3"):
        return compose("report", overrides=list(overrides))


def episode(name: str, success: bool, stable: bool, posture: float | None, rng) -> EpisodeResult:
    return EpisodeResult(
        object_name=name, success=success, stable=stable, functional=True if success else None,
        posture=posture, hand_affordance_distance=0.02,
        posture_error_deg=None if posture is None else 45 - posture * 0.45,
        lifted=success, reward=float(rng.normal()), diverged=False, grasped_steps=120 if success else 0,
    )


def write_run(root, method: str, noise: str, seed: int, success_rate: float, posture: float,
              reward: str | None = None, method_reward: str | None = None, graded_failures: bool = False,
              code_version: str | None = None, overrides: list[str] | None = None):
    """A run dir as training and ``python -m dexvip.evaluate`` leave it, with made-up numbers. Without ``reward``
    and ``method_reward`` as older runs, which do not record them; ``graded_failures``: a Posture on failed
    episodes too (the evaluation gives none), so that a method that never grasps still pairs on Posture."""
    rng = np.random.default_rng(seed)
    run_dir = root / f"{method}-{reward}-{noise}-{seed}"
    (run_dir / ".hydra").mkdir(parents=True)
    method_cfg = {"name": method, **({"reward": method_reward} if method_reward else {})}
    (run_dir / ".hydra" / "config.yaml").write_text(OmegaConf.to_yaml(
        {"method": method_cfg, "noise": {"name": noise}, "seed": seed, **({"reward": {"name": reward}} if reward else {})}))
    if overrides is not None:
        (run_dir / ".hydra" / "overrides.yaml").write_text(OmegaConf.to_yaml(overrides))
    if code_version:
        (run_dir / "summary.json").write_text(json.dumps({"run": {"method": method, "code_version": code_version}}))
    with (run_dir / "metrics.jsonl").open("w") as handle:
        for k in range(1, 6):
            handle.write(json.dumps({"frames": 1000 * k + seed, "success_rate": success_rate * k / 5}) + "\n")
    records = []
    for index, name in enumerate(OBJECTS):
        for k in range(EPISODES):
            success = k < round(success_rate * EPISODES)
            spec = EpisodeSpec(index, name, k, math.pi * k / (EPISODES - 1))
            joints = rng.normal(scale=0.1, size=30) + index
            graded = posture if success or graded_failures else None
            records.append(EpisodeRecord(spec, episode(name, success, success and k % 2 == 0, graded, rng), joints))
    info = {"method": method, "noise": noise, "seed": seed, "priors": None,
            **({"reward": reward, "method_reward": method_reward} if reward else {})}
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
    index = (out / "README.md").read_text()
    for name in FIGURES:
        assert f"({name})" in index
    assert "| dexvip | 2 | 24 |" in index and "| dexvip (noise heavy) | 2 | 24 |" in index
    assert "| graff | 1 | 2 |" in index  # the real smoke run, evaluated on 2 episodes
    # dexvip grasps every episode, touch none: the paired success difference is 100 on all 24 pairs, 2 seeds.
    assert "| touch | Success | 100.0 [100.0, 100.0] | 1.00 | 24 | 2 |" in index
    # Functionality pairs only episodes both methods grasped: none here.
    assert "| touch | Functionality | – [–, –] | – | 0 | 2 |" in index
    # Each grasp of the made-up runs ends 2 cm from the affordance region.
    assert "| dexvip | 100.0 ± 0.0 (2 seeds) | 2.0 cm (24 grasps) |" in index
    # Comparisons stay within one noise setting; the question on noise pairs the noisy runs with the noise-free:
    # 6 of 12 episodes a seed succeed under noise, all 12 without (ties half: 6 of 24 pairs).
    assert "| dexvip (noise heavy) | Success |" not in index
    assert ("**Under noise** (success; the paper: 64% under heavy noise against 68% without): dexvip (noise heavy) "
            "50.0 ± 0.0 (2 seeds) against dexvip 100.0 ± 0.0 (2 seeds), 0.50x; paired P(improvement) of the noisy "
            "over the noise-free 0.25 (24 pairs, 2 seeds). **Answer** (does dexvip keep its noise-free Success under "
            "noise?): dexvip (noise heavy): no, lower.") in index
    assert "| mug_standin | 12 |" in index and "| cup_standin | 12 |" in index
    # The real run ran 2 mug episodes, at 0 and 180 degrees: they pair with dexvip's episodes at those yaws.
    assert re.search(r"^\| graff \| Success \| .* \| 2 \| 1 \|$", index, re.MULTILINE)
    assert "2 seeds x 12 episodes per cell" in index
    if priors:
        assert "4 objects' consensus human poses" in index
    summary = (out / "summary.csv").read_text().splitlines()
    assert summary[0].startswith("method,reward,noise,seeds,episodes,success_mean,success_std")
    assert any(line.startswith("dexvip,,none,2,24,100.0,0.0") for line in summary)  # older runs: no reward


def test_report_of_an_empty_sweep_exits_with_one_line(tmp_path):
    with pytest.raises(SystemExit) as exit_info:
        run(report_config(f"dirs=[{tmp_path}]"))
    text = str(exit_info.value.code)
    assert text.startswith("report: no run found in") and "\n" not in text


def first_table(text: str) -> list[str]:
    """The lines of the first markdown table of ``text``: from its first line starting with ``|`` to the next blank."""
    lines = text.splitlines()
    start = next(i for i, line in enumerate(lines) if line.startswith("|"))
    end = next((i for i in range(start, len(lines)) if not lines[i].strip()), len(lines))
    return lines[start:end]


def build(tmp_path, root, *overrides: str) -> str:
    out = tmp_path / "report"
    build_report(OmegaConf.to_object(report_config(f"dirs=[{root}]", f"out_dir={out}", *overrides)))
    return (out / "README.md").read_text()


@pytest.fixture
def compared(tmp_path):
    """dexvip (its own reward), its variant reward=aff_touch (also under heavy noise) and graff, 2 seeds each but
    the noisy variant; graff never grasps, yet has a Posture of 60 on every episode, below dexvip's 70."""
    root = tmp_path / "sweep"
    for seed in (0, 1):
        write_run(root, "dexvip", "none", seed, 1.0, 70.0, reward="full", method_reward="full", code_version="abc1234",
                  overrides=["experiment=cpu_compare", f"seed={seed}", "method=dexvip"])
        write_run(root, "dexvip", "none", seed, 0.5, 50.0, reward="aff_touch", method_reward="full",
                  overrides=["experiment=cpu_compare", f"seed={seed}", "method=dexvip", "reward=aff_touch"])
        write_run(root, "graff", "none", seed, 0.0, 60.0, reward="aff", method_reward="aff", graded_failures=True,
                  code_version="abc1234")
    write_run(root, "dexvip", "heavy", 0, 0.5, 50.0, reward="aff_touch", method_reward="full")
    return root


def test_a_variant_is_its_own_group(compared, tmp_path):
    assert group_name("dexvip", "heavy", "aff_touch") == "dexvip (reward aff_touch, noise heavy)"
    assert group_name("dexvip", "heavy") == "dexvip (noise heavy)"
    groups = group_runs([load_run(path) for path in sorted(compared.iterdir())])
    assert list(groups) == ["dexvip", "dexvip (reward aff_touch)", "dexvip (reward aff_touch, noise heavy)", "graff"]
    assert [r.seed for r in groups["dexvip (reward aff_touch)"]] == [0, 1]
    report = build(tmp_path, compared)
    assert "| dexvip | 2 | 24 | 100.0 ± 0.0 |" in report
    assert "| dexvip (reward aff_touch) | 2 | 24 | 50.0 ± 0.0 |" in report
    assert "| dexvip (reward aff_touch, noise heavy) | 1 | 12 |" in report
    # The variant is compared with dexvip as a method of its own: dexvip grasps the 12 pairs the variant does not.
    assert "| dexvip (reward aff_touch) | Success | 50.0 [" in report
    summary = (tmp_path / "report" / "summary.csv").read_text().splitlines()
    assert any(line.startswith("dexvip,full,none,2,24,100.0,0.0") for line in summary)
    assert any(line.startswith("dexvip,aff_touch,none,2,24,50.0,0.0") for line in summary)
    assert any(line.startswith("dexvip,aff_touch,heavy,1,12,50.0,0.0") for line in summary)


def test_the_first_table_ends_with_dexvip_vs_graff_and_the_questions_follow(compared, tmp_path):
    report = build(tmp_path, compared)
    table = first_table(report)
    assert table[0].startswith("| method | seeds | episodes | Success |")
    assert table[-1] == "dexvip_vs_graff posture=1.00 success=1.00"
    assert report.index("## Summary") < report.index("## Questions") < report.index("![")
    questions = report[report.index("## Questions"):report.index("## Runs")]
    assert ("**Posture**: dexvip vs graff: P(improvement) 1.00, mean paired difference 10.0 [10.0, 10.0] "
            "(24 pairs, 2 seeds); dexvip vs noprior: n/a (no noprior runs)") in questions
    assert ("dexvip 100.0 ± 0.0 (2 seeds) vs graff 0.0 ± 0.0 (2 seeds); paired P(improvement) 1.00 "
            "(24 pairs, 2 seeds)") in questions
    # write_run's training (5000 frames) is one window, and graff's success there is 0.
    assert "n/a (graff's final training success, its window ending at 100k, is 0.0%: there is nothing to reach)" in questions
    assert "| dexvip | 100.0 ± 0.0 (2 seeds) | 2.0 cm (24 grasps) | n/a (no com runs) | n/a (no noprior runs) |" in questions
    assert "Functionality** of the affordance methods and the controls (a grasp is functional with its hand points " \
        "on average within 3 cm of the region):" in questions
    assert "| graff | – (2 seeds) | – (no grasp) |" in questions
    assert "| com | n/a (no com runs) |  |  |  |" in questions
    assert ("**Answer** (is dexvip's Posture higher than graff's and noprior's? Posture is measured on successful "
            "grasps): against graff: yes; against noprior: cannot be told (no noprior runs).") in questions
    assert "**Answer** (is dexvip's Success at least graff's?): yes, higher." in questions
    assert ("**Answer** (is the Functionality of dexvip and graff higher than com's and noprior's? Functionality is "
            "measured on successful grasps): dexvip against com: cannot be told (no com runs); dexvip against "
            "noprior: cannot be told (no noprior runs); graff against com: cannot be told (no com runs); graff "
            "against noprior: cannot be told (no noprior runs).") in questions
    reproduce = report[report.index("## Reproduce"):]
    assert f"python -m dexvip.report 'dirs=[{compared}]' out_dir={tmp_path / 'report'}" in reproduce
    assert "- dexvip: `python -m dexvip.train -m experiment=cpu_compare method=dexvip seed=0,1`" in reproduce
    assert ("- dexvip (reward aff_touch): `python -m dexvip.train -m experiment=cpu_compare method=dexvip "
            "reward=aff_touch seed=0,1`") in reproduce
    assert "- graff: seeds 0, 1 without `.hydra/overrides.yaml`" in reproduce
    assert "- `abc1234`: 4 runs" in reproduce and "- `unknown`: 3 runs" in reproduce


def test_without_graff_the_headline_is_not_available(tmp_path):
    root = tmp_path / "sweep"
    write_run(root, "dexvip", "none", 0, 1.0, 70.0, reward="full", method_reward="full")
    report = build(tmp_path, root)
    assert first_table(report)[-1] == "dexvip_vs_graff posture=n/a success=n/a"
    assert "**Success** of dexvip vs graff: n/a (no graff runs)" in report
    assert "n/a (no graff runs)" in report[report.index("**Speed of learning**"):]


def write_training(root, method: str, seed: int, window_success: list[float]):
    """A training-only run: two records per 100k-frame window, ±5 points around ``window_success`` (%)."""
    run_dir = root / f"{method}-{seed}"
    (run_dir / ".hydra").mkdir(parents=True)
    (run_dir / ".hydra" / "config.yaml").write_text(
        OmegaConf.to_yaml({"method": {"name": method}, "noise": {"name": "none"}, "seed": seed}))
    with (run_dir / "metrics.jsonl").open("w") as handle:
        for k, value in enumerate(window_success, start=1):
            for frames, offset in ((k * 100_000 - 50_000, -5.0), (k * 100_000, 5.0)):
                handle.write(json.dumps({"frames": frames, "success_rate": (value + offset) / 100}) + "\n")
    return run_dir


def training_groups(root, dexvip: list[float]):
    """graff's two seeds average 10, 20, ..., 50% over the five windows: its final 50% first at 500k frames."""
    write_training(root, "graff", 0, [5, 15, 25, 35, 45])
    write_training(root, "graff", 1, [15, 25, 35, 45, 55])
    write_training(root, "dexvip", 0, dexvip)
    return group_runs([load_run(path) for path in sorted(root.iterdir())])


def test_frames_to_reach_graffs_final_training_success(tmp_path):
    groups = training_groups(tmp_path, [20, 40, 60, 60, 60])
    graff = learning_curve(groups["graff"], 100_000)
    assert [end for end, _ in graff] == [100_000, 200_000, 300_000, 400_000, 500_000]
    assert [round(value, 6) for _, value in graff] == [10.0, 20.0, 30.0, 40.0, 50.0]
    assert frames_to_reach(learning_curve(groups["dexvip"], 100_000), graff[-1][1]) == 300_000
    assert frames_to_reach(graff, graff[-1][1]) == 500_000
    answer = speed_answer(groups, "dexvip")
    assert ("graff's final 50.0% (its window ending at 500k) is reached by dexvip (1 seed) at 300k frames, "
            "graff (2 seeds) at 500k frames") in answer
    assert answer.endswith("ratio 0.60 (dexvip's frames / graff's, below 1: faster; the paper: 0.8). **Answer** (does "
                           "dexvip reach graff's final training success in fewer frames?): yes.")


def test_a_graff_that_never_grasped_leaves_nothing_to_reach(tmp_path):
    write_training(tmp_path, "graff", 0, [0, 0, 0])
    write_training(tmp_path, "dexvip", 0, [0, 20, 40])
    groups = group_runs([load_run(path) for path in sorted(tmp_path.iterdir())])
    answer = speed_answer(groups, "dexvip")
    assert answer.endswith("n/a (graff's final training success, its window ending at 300k, is 0.0%: there is "
                           "nothing to reach). **Answer** (does dexvip reach graff's final training success in fewer "
                           "frames?): not tested: graff did not learn.")


def test_a_graff_that_trained_to_some_success_but_never_grasped_in_evaluation_is_no_level_to_reach(tmp_path):
    write_run(tmp_path, "dexvip", "none", 0, 1.0, 70.0)
    graff = write_run(tmp_path, "graff", "none", 0, 0.0, 0.0)
    (graff / "metrics.jsonl").write_text(json.dumps({"frames": 1000, "success_rate": 0.02}) + "\n")
    groups = group_runs([load_run(path) for path in sorted(tmp_path.iterdir())])
    assert speed_answer(groups, "dexvip").endswith(
        "not tested: graff (12 episodes) made no successful grasp in evaluation, so its final training success "
        "(2.0%) is no level of skill to reach.")


def test_a_reference_below_graffs_final_success_does_not_reach_it(tmp_path):
    groups = training_groups(tmp_path, [20, 30, 40, 45, 45])
    assert frames_to_reach(learning_curve(groups["dexvip"], 100_000), 50.0) is None
    answer = speed_answer(groups, "dexvip")
    assert answer.endswith("dexvip (1 seed): not reached (by 500k), graff (2 seeds) at 500k frames; ratio n/a. "
                           "**Answer** (does dexvip reach graff's final training success in fewer frames?): no, dexvip "
                           "did not reach it.")


@pytest.mark.parametrize(("dexvip_success", "answer"), [(0.5, "yes, as high (the interval of the paired difference "
                                                                 "holds 0)"), (0.0, "no, lower"), (1.0, "yes, higher")])
def test_the_success_answer_reads_the_interval_of_the_paired_difference(tmp_path, dexvip_success, answer):
    write_run(tmp_path / "sweep", "dexvip", "none", 0, dexvip_success, 70.0)
    write_run(tmp_path / "sweep", "graff", "none", 0, 0.5, 60.0)
    report = build(tmp_path, tmp_path / "sweep")
    assert f"**Answer** (is dexvip's Success at least graff's?): {answer}." in report


ORACLE = {  # the format of results/oracle/metrics/results.json (write_evaluation), two of its objects and one more
    "run": {"policy": "oracle"}, "episodes": 30,
    "overall": {"success": 38.9, "stability": 31.9, "functionality": 81.0, "posture": 66.4, "episodes": 30},
    "per_object": {
        "apple": {"success": 70.0, "stability": 50.0, "functionality": 100.0, "posture": 69.2, "episodes": 10},
        "mug": {"success": 0.0, "stability": 0.0, "functionality": None, "posture": None, "episodes": 10},
        "cup_standin": {"success": 80.0, "stability": 40.0, "functionality": 12.5, "posture": 67.4, "episodes": 10},
    },
}


def test_the_oracle_section_lists_the_runs_objects_first(tmp_path):
    root = tmp_path / "sweep"
    write_run(root, "dexvip", "none", 0, 1.0, 70.0)
    oracle = tmp_path / "oracle.json"
    oracle.write_text(json.dumps(ORACLE))
    report = build(tmp_path, root, f"oracle_results={oracle}")
    section = report[report.index("## The scripted oracle (reference for Functionality and Posture)"):]
    assert "first the objects of this report's runs (1 of their 2)" in section
    rows = [line for line in section.splitlines() if line.startswith("| ") and not line.startswith("| object")]
    assert rows == ["| cup_standin | 10 | 80.0 | 40.0 | 12.5 | 67.4 |", "| apple | 10 | 70.0 | 50.0 | 100.0 | 69.2 |",
                    "| mug | 10 | 0.0 | 0.0 | – | – |", "| overall | 30 | 38.9 | 31.9 | 81.0 | 66.4 |"]
    assert f"oracle_results={oracle}" in report[report.index("## Reproduce"):]


def test_a_missing_oracle_file_is_a_one_line_error(tmp_path):
    root = tmp_path / "sweep"
    write_run(root, "dexvip", "none", 0, 1.0, 70.0)
    with pytest.raises(SystemExit) as exit_info:
        run(report_config(f"dirs=[{root}]", f"oracle_results={tmp_path / 'absent.json'}"))
    assert str(exit_info.value.code) == f"report: oracle_results: no such file {tmp_path / 'absent.json'}"
    assert not (root / "report").exists()


def test_an_oracle_evaluation_beside_the_report_is_its_reference_by_default(tmp_path):
    root = tmp_path / "sweep"
    write_run(root, "dexvip", "none", 0, 1.0, 70.0)
    beside = tmp_path / "report" / "oracle" / "results.json"
    beside.parent.mkdir(parents=True)
    beside.write_text(json.dumps(ORACLE))
    report = build(tmp_path, root)
    assert "| cup_standin | 10 | 80.0 | 40.0 | 12.5 | 67.4 |" in report
    assert "oracle_results=" not in report[report.index("## Reproduce"):]
