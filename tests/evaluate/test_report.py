"""``python -m dexvip.report`` on a synthetic sweep (written by the evaluation's own writers) plus one real run."""

from __future__ import annotations

import csv
import json
import math
import re
import shlex

import numpy as np
import pytest
from hydra import compose, initialize_config_dir
from omegaconf import OmegaConf
from PIL import Image

from dexvip import paths
from dexvip.evaluation.metrics import EpisodeResult, Protocol, summarize
from dexvip.evaluation.protocol import EpisodeSpec
from dexvip.evaluation.rollout import EpisodeRecord, Evaluation
from dexvip.evaluation.writers import write_evaluation, write_robustness
from dexvip.reporting.build import build_report
from dexvip.reporting.cli import register_config, run
from dexvip.reporting.compact import read_compact
from dexvip.reporting.figures import plot_seed_values, seed_values
from dexvip.reporting.questions import frames_to_reach, learning_curve, speed_answer
from dexvip.reporting.runs import group_name, group_runs, load_run

PROTOCOL = Protocol(200, 50, 1.0, 50, 0.03, 45.0)
OBJECTS = ("mug_standin", "cup_standin")  # the smoke run's object first
EPISODES = 6
# The sweep fixture's figures: no Posture question's (of dexvip, graff and noprior only dexvip grasps).
FIGURES = ("training_curves.png", "metrics.png", "question_success.png", "question_speed.png", "question_noise.png",
           "tsne.png", "robustness.png")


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
              code_version: str | None = None, overrides: list[str] | None = None, noise_schedule: str | None = None):
    """A run dir as training and ``python -m dexvip.evaluate`` leave it, with made-up numbers. Without ``reward``
    and ``method_reward`` (or ``noise_schedule``) as older runs, which do not record them; ``graded_failures``: a
    Posture on failed episodes too (the evaluation gives none), so that a method that never grasps still pairs on
    Posture."""
    rng = np.random.default_rng(seed)
    run_dir = root / "-".join(str(part) for part in (method, reward, noise, noise_schedule, seed) if part is not None)
    (run_dir / ".hydra").mkdir(parents=True)
    method_cfg = {"name": method, **({"reward": method_reward} if method_reward else {})}
    schedule_cfg = {"noise_schedule": {"name": noise_schedule}} if noise_schedule else {}
    (run_dir / ".hydra" / "config.yaml").write_text(OmegaConf.to_yaml(
        {"method": method_cfg, "noise": {"name": noise}, "seed": seed, **schedule_cfg,
         **({"reward": {"name": reward}} if reward else {})}))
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


def write_unseen_evaluation(run_dir, held_out: str, objects: tuple[str, ...], success_rate: float, seed: int) -> None:
    """``<run>/eval-<held_out>`` as ``python -m dexvip.evaluate objects=<held_out>`` leaves it, made-up numbers."""
    rng = np.random.default_rng(100 + seed)
    records = [EpisodeRecord(EpisodeSpec(index, name, k, math.pi * k / (EPISODES - 1)),
                             episode(name, k < round(success_rate * EPISODES), False, 50.0, rng), np.zeros(30))
               for index, name in enumerate(objects) for k in range(EPISODES)]
    info = {"method": "dexvip", "noise": "none", "seed": seed, "priors": None, "trained_objects": list(OBJECTS),
            "unseen_objects": list(objects)}
    write_evaluation(run_dir / f"eval-{held_out}", Evaluation(records, 10.0, 4, 1, PROTOCOL), info)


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


NUMBER = re.compile(r"-?\d+(?:\.\d+)?")


def numbers(text: str) -> list[float]:
    """The numbers written in ``text``, in order (``300k`` is 300)."""
    return [float(n) for n in NUMBER.findall(text)]


def frames(text: str) -> int:
    """A frame count as the report writes it: ``300k`` or ``1.2M``."""
    return round(float(text[:-1]) * {"k": 1e3, "M": 1e6}[text[-1]])


def markdown_tables(text: str) -> list[tuple[list[str], list[dict[str, str]]]]:
    """Every Markdown table of ``text`` (a block of lines starting with ``|``): its header's cells and its rows,
    each keyed by the header (the rule line under the header left out)."""
    tables, block = [], []
    for line in [*text.splitlines(), ""]:
        if line.startswith("|"):
            block.append([cell.strip() for cell in line.strip()[1:-1].split("|")])
        elif block:
            tables.append((block[0], [dict(zip(block[0], cells)) for cells in block[2:]]))
            block = []
    return tables


def table(text: str, first_column: str) -> list[dict[str, str]]:
    """The rows of the first table of ``text`` whose header starts with ``first_column``."""
    return next(rows for header, rows in markdown_tables(text) if header[0] == first_column)


def table_after(text: str, line_start: str) -> list[dict[str, str]]:
    """The rows of the first table after the first line of ``text`` starting with ``line_start``."""
    lines = text.splitlines()
    start = next(i for i, line in enumerate(lines) if line.startswith(line_start))
    return markdown_tables("\n".join(lines[start + 1:]))[0][1]


def keyed(rows: list[dict[str, str]], *columns: str) -> dict:
    """``rows`` keyed by their cell in ``columns`` (a tuple of cells for several)."""
    return {(row[columns[0]] if len(columns) == 1 else tuple(row[c] for c in columns)): row for row in rows}


def section(report: str, title: str) -> str:
    """The report's section headed ``## title``, up to the next heading."""
    lines = report.splitlines()
    start = lines.index(f"## {title}")
    end = next((i for i in range(start + 1, len(lines)) if lines[i].startswith("## ")), len(lines))
    return "\n".join(lines[start:end])


def questions(report: str) -> dict[str, str]:
    """The bullets of the Questions section keyed by their bold topic: ``- **Posture**: ...`` -> ``Posture``."""
    found = re.finditer(r"^- \*\*(?P<topic>[^*]+)\*\*(?P<text>.*)$", section(report, "Questions"), re.MULTILINE)
    return {match["topic"]: match["text"] for match in found}


def statement(text: str) -> str:
    """What a question's bullet says before its answer, without the parenthesis that titles it."""
    said = text.split("**Answer**")[0].strip()
    return said[said.index("): ") + 3:] if said.startswith("(") else said.removeprefix(":").strip()


def verdicts(text: str) -> list[str]:
    """The verdicts of an answer, one per pair compared: ``**Answer** (the question): a; b.`` -> ``[a, b]``."""
    answer = text[text.index("**Answer** ("):]
    return answer[answer.index("): ") + 3:].removesuffix(".").split("; ")


def first_table(text: str) -> list[str]:
    """The lines of the first markdown table of ``text``: from its first line starting with ``|`` to the next blank."""
    lines = text.splitlines()
    start = next(i for i, line in enumerate(lines) if line.startswith("|"))
    end = next((i for i in range(start, len(lines)) if not lines[i].strip()), len(lines))
    return lines[start:end]


def headline(report: str) -> tuple[str, dict[str, str]]:
    """The line under the summary table, ``dexvip_vs_graff posture=1.00 success=1.00``: its name and values."""
    name, *values = first_table(report)[-1].split()
    return name, dict(value.split("=", 1) for value in values)


def report_command(report: str, which: int = 0) -> list[str]:
    """The arguments of the Reproduce section's commands that write the report again: from the runs it read
    (``which=0``), then from its compact tables (``which=1``)."""
    lines = [line for line in section(report, "Reproduce").splitlines() if line.startswith("python -m dexvip.report ")]
    assert len(lines) == 2
    return shlex.split(lines[which])[3:]


def summary_csv(path) -> tuple[list[str], list[dict[str, str]]]:
    """``summary.csv``'s columns and rows."""
    with path.open(newline="") as handle:
        reader = csv.DictReader(handle)
        return list(reader.fieldnames), list(reader)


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
    printed = re.search(r"\((\d+) figures: (.*)\)$", capsys.readouterr().out.strip())
    assert int(printed[1]) == len(FIGURES) and printed[2].split(", ") == sorted(FIGURES)
    for name in FIGURES:
        with Image.open(out / name) as image:
            assert image.width > 300 and image.height > 200, name
    index = (out / "README.md").read_text()
    assert sorted(re.findall(r"!\[[^]]*\]\(([^)]+)\)", index)) == sorted(FIGURES)
    assert section(index, "Question: Posture").splitlines()[-1] == (
        "Not drawn: fewer than two of dexvip, graff, noprior have a Posture (a successful grasp in evaluation).")
    summary = keyed(table(section(index, "Summary"), "method"), "method")
    # The real smoke run (graff) was evaluated on 2 episodes.
    assert {name: (int(row["seeds"]), int(row["episodes"])) for name, row in summary.items()} == {
        "dexvip": (2, 24), "dexvip (noise heavy)": (2, 24), "touch": (2, 24), "graff": (1, 2)}
    # Intervals over seeds: dexvip succeeds in every episode of both seeds; under heavy noise each seed in 6 of
    # its 12, so the seed means agree and only the episodes' resampling widens the interval (IQM: none).
    results = keyed(table(section(index, "Results"), "method"), "method", "metric")
    clean, noisy = results["dexvip", "Success"], results["dexvip (noise heavy)", "Success"]
    assert numbers(clean["mean [CI]"]) == numbers(clean["IQM [CI]"]) == [100.0, 100.0, 100.0]
    assert (clean["per seed"], int(clean["seeds"]), int(clean["episodes"])) == ("100.0, 100.0", 2, 24)
    low, high = numbers(noisy["mean [CI]"])[1:]
    assert numbers(noisy["mean [CI]"])[0] == 50.0 and 15.0 < low < 50.0 < high < 85.0
    assert numbers(noisy["IQM [CI]"]) == [50.0, 50.0, 50.0] and noisy["per seed"] == "50.0, 50.0"
    assert numbers(results["dexvip", "Posture"]["mean [CI]"]) == [70.0, 70.0, 70.0]
    assert ("touch", "Posture") not in results  # no grasp, no Posture
    paired = keyed(table(section(index, "Paired comparisons"), "dexvip vs"), "dexvip vs", "metric")
    # dexvip grasps every episode, touch none: the paired success difference is 100 on both seed pairs;
    # Functionality pairs only episodes both methods grasped: none here.
    touch, functionality = paired["touch", "Success"], paired["touch", "Functionality"]
    assert numbers(touch["mean paired difference [95% CI]"]) == [100.0, 100.0, 100.0]
    assert (float(touch["P(improvement)"]), int(touch["pairs"]), int(touch["seeds"])) == (1.0, 2, 2)
    assert numbers(functionality["mean paired difference [95% CI]"] + functionality["P(improvement)"]) == []
    assert (int(functionality["pairs"]), int(functionality["seeds"])) == (0, 2)
    # The real run ran 2 mug episodes, at 0 and 180 degrees: its seed pairs with dexvip's first on those yaws.
    assert (int(paired["graff", "Success"]["pairs"]), int(paired["graff", "Success"]["seeds"])) == (1, 1)
    # Each grasp of the made-up runs ends 2 cm from the affordance region.
    dexvip = keyed(table(section(index, "Questions"), "Functionality"), "Functionality")["dexvip"]
    assert numbers(dexvip["mean ± std over seeds"]) == [100.0, 0.0, 2]
    assert numbers(dexvip["hand–affordance distance of the grasps (median)"]) == [2.0, 24]
    # Comparisons stay within one noise setting; the question on noise pairs the noisy runs with the noise-free:
    # 6 of 12 episodes a seed succeed under noise, all 12 without.
    assert "dexvip (noise heavy)" not in {other for other, _ in paired}
    under_noise = questions(index)["Under noise"]
    # noisy 50 ± 0 (2 seeds), noise-free 100 ± 0 (2 seeds), ratio 0.5; P(improvement) 0 over 2 seed pairs (each
    # noisy seed's 50 below its noise-free seed's 100)
    assert numbers(statement(under_noise)) == [50.0, 0.0, 2, 100.0, 0.0, 2, 0.5, 0.0, 2, 2]
    assert verdicts(under_noise) == ["dexvip (noise heavy): no, lower"]
    per_object = keyed(table_after(section(index, "Per object"), "**dexvip** ("), "object")
    assert {name: int(row["episodes (all seeds)"]) for name, row in per_object.items()} == {"mug_standin": 12,
                                                                                         "cup_standin": 12}
    robustness = section(index, "Robustness")
    (cell_line,) = (line for line in robustness.splitlines() if line.startswith("**dexvip**:"))
    assert numbers(cell_line) == [2, 12]  # seeds, episodes per cell
    grid = table_after(robustness, "**dexvip**:")
    assert [row["mass \\ scale"] for row in grid] == ["0.5", "1", "1.5"]
    assert {row[scale] for row in grid for scale in ("0.8x", "1.2x")} == {"100.0"}
    if priors:
        caption = [line for line in section(index, "TSNE of hand poses (Supp. C)").splitlines() if line][-1]
        assert re.search(r"(\d+) objects' consensus human poses", caption)[1] == "4"
    header, rows = summary_csv(out / "summary.csv")
    assert header[:8] == ["method", "reward", "noise", "noise_schedule", "seeds", "episodes", "success_mean", "success_std"]
    row = next(row for row in rows if (row["method"], row["noise"]) == ("dexvip", "none"))
    assert row["reward"] == ""  # older runs: no reward
    assert (int(row["seeds"]), int(row["episodes"]), float(row["success_mean"]), float(row["success_std"])) == (
        2, 24, 100.0, 0.0)


def test_report_of_an_empty_sweep_exits_with_one_line(tmp_path):
    with pytest.raises(SystemExit) as exit_info:
        run(report_config(f"dirs=[{tmp_path}]"))
    text = str(exit_info.value.code)
    assert text.startswith("report: no run found in") and "\n" not in text


def build(tmp_path, root, *overrides: str) -> str:
    """The report of ``root``'s runs on 200 resamples (rliable's IQM interval is most of a report's time; the
    tests that use it check intervals that every resample gives, or only their order)."""
    out = tmp_path / "report"
    build_report(OmegaConf.to_object(report_config(f"dirs=[{root}]", f"out_dir={out}", "resamples=200", *overrides)))
    return (out / "README.md").read_text()


@pytest.fixture
def compared(tmp_path):
    """dexvip (its own reward), its variant reward=aff_touch (also under heavy noise) and graff, 2 seeds each but
    the noisy variant; graff never grasps, yet has a Posture of 60 on every episode, below dexvip's 70."""
    root = tmp_path / "sweep"
    for seed in (0, 1):
        write_run(root, "dexvip", "none", seed, 1.0, 70.0, reward="full", method_reward="full", code_version="abc1234",
                  overrides=["experiment=compare", f"seed={seed}", "method=dexvip"])
        write_run(root, "dexvip", "none", seed, 0.5, 50.0, reward="aff_touch", method_reward="full",
                  overrides=["experiment=compare", f"seed={seed}", "method=dexvip", "reward=aff_touch"])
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
    summary = table(section(report, "Summary"), "method")
    assert [(row["method"], int(row["seeds"]), int(row["episodes"]), numbers(row["Success"])) for row in summary] == [
        ("dexvip", 2, 24, [100.0, 0.0]), ("dexvip (reward aff_touch)", 2, 24, [50.0, 0.0]),
        ("dexvip (reward aff_touch, noise heavy)", 1, 12, [50.0, 0.0]), ("graff", 2, 24, [0.0, 0.0])]
    # The variant is compared with dexvip as a method of its own: dexvip grasps the 12 pairs the variant does not.
    paired = keyed(table(section(report, "Paired comparisons"), "dexvip vs"), "dexvip vs", "metric")
    variant = paired["dexvip (reward aff_touch)", "Success"]
    assert numbers(variant["mean paired difference [95% CI]"])[0] == 50.0 and int(variant["pairs"]) == 2
    _, rows = summary_csv(tmp_path / "report" / "summary.csv")
    assert {(r["method"], r["reward"], r["noise"]): (int(r["seeds"]), int(r["episodes"]), float(r["success_mean"]),
                                                     float(r["success_std"])) for r in rows} == {
        ("dexvip", "full", "none"): (2, 24, 100.0, 0.0), ("dexvip", "aff_touch", "none"): (2, 24, 50.0, 0.0),
        ("dexvip", "aff_touch", "heavy"): (1, 12, 50.0, 0.0), ("graff", "aff", "none"): (2, 24, 0.0, 0.0)}


def test_the_first_table_ends_with_dexvip_vs_graff_and_the_questions_follow(compared, tmp_path):
    report = build(tmp_path, compared)
    assert markdown_tables(report)[0][0][:4] == ["method", "seeds", "episodes", "Success"]
    assert headline(report) == ("dexvip_vs_graff", {"posture": "1.00", "success": "1.00"})
    assert report.index("## Summary") < report.index("## Questions") < report.index("![")
    asked = questions(report)
    against_graff, against_noprior = statement(asked["Posture"]).removesuffix(".").split("; ")
    assert numbers(against_graff) == [1.0, 10.0, 10.0, 10.0, 2, 2]  # P(improvement), difference [CI], pairs, seeds
    assert against_noprior.endswith(": n/a (no noprior runs)")
    assert verdicts(asked["Posture"]) == ["against graff: yes", "against noprior: cannot be told (no noprior runs)"]
    # dexvip 100 ± 0 (2 seeds) vs graff 0 ± 0 (2 seeds); P(improvement) 1 over 2 seed pairs
    assert numbers(statement(asked["Success"])) == [100.0, 0.0, 2, 0.0, 0.0, 2, 1.0, 2, 2]
    assert verdicts(asked["Success"]) == ["yes, higher"]
    # write_run's training (5000 frames) is one window, and graff's success there is 0.
    assert numbers(statement(asked["Speed of learning"])) == [100, 0.0]  # its window's end (k frames), its success
    assert verdicts(asked["Speed of learning"]) == ["not tested: graff did not learn"]
    assert numbers(asked["Functionality"]) == [3.0]  # the protocol's threshold (cm)
    functionality = keyed(table(section(report, "Questions"), "Functionality"), "Functionality")
    assert list(functionality) == ["dexvip", "graff", "com", "noprior"]
    assert [numbers(cell) for cell in list(functionality["dexvip"].values())[1:3]] == [[100.0, 0.0, 2], [2.0, 24]]
    assert list(functionality["dexvip"].values())[3:] == ["n/a (no com runs)", "n/a (no noprior runs)"]
    assert list(functionality["graff"].values())[1:3] == ["– (2 seeds)", "– (no grasp)"]
    assert list(functionality["com"].values())[1:] == ["n/a (no com runs)", "", "", ""]
    (answer,) = (line for line in section(report, "Questions").splitlines() if line.startswith("**Answer**"))
    assert verdicts(answer) == [f"{name} against {control}: cannot be told (no {control} runs)"
                                for name in ("dexvip", "graff") for control in ("com", "noprior")]
    assert report_command(report) == [f"dirs=[{compared}]", f"out_dir={tmp_path / 'report'}", "resamples=200"]
    reproduce = section(report, "Reproduce")
    commands = {name: shlex.split(command) for name, command in re.findall(r"^- (.+?): `(.+)`$", reproduce, re.MULTILINE)}
    train = ["python", "-m", "dexvip.train", "-m", "experiment=compare", "method=dexvip"]
    assert commands == {"dexvip": [*train, "seed=0,1"], "dexvip (reward aff_touch)": [*train, "reward=aff_touch", "seed=0,1"]}
    unknown = dict(re.findall(r"^- (.+?): seeds (.+) without `\.hydra/overrides\.yaml`$", reproduce, re.MULTILINE))
    assert unknown == {"dexvip (reward aff_touch, noise heavy)": "0", "graff": "0, 1"}
    versions = {version: int(n) for version, n in re.findall(r"^- `([^`]+)`: (\d+) runs?$", reproduce, re.MULTILINE)}
    assert versions == {"abc1234": 4, "unknown": 3}


def test_without_graff_the_headline_is_not_available(tmp_path):
    root = tmp_path / "sweep"
    write_run(root, "dexvip", "none", 0, 1.0, 70.0, reward="full", method_reward="full")
    report = build(tmp_path, root)
    assert headline(report) == ("dexvip_vs_graff", {"posture": "n/a", "success": "n/a"})
    asked = questions(report)
    assert asked["Success"].endswith(": n/a (no graff runs)")
    assert asked["Speed of learning"].endswith(": n/a (no graff runs)")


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


def speed_numbers(answer: str) -> dict:
    """The numbers of ``speed_answer``: graff's final training success (%) and the end of its window (frames),
    each group's (seeds, frames) to reach it (None: not reached), and the ratio of the frames."""
    said = statement(answer.removeprefix("**Speed of learning** "))
    level = re.search(r"final (?P<level>[\d.]+)% \(its window ending at (?P<end>\S+)\)", said)
    reached = {name: (int(seeds), frames(at) if at else None) for name, seeds, at in
               re.findall(r"(\w+) \((\d+) seeds?\)(?: at (\S+) frames|: not reached)", said)}
    return {"level": level["level"], "level_window_end": frames(level["end"]), "reached": reached,
            "ratio": re.search(r"; ratio (n/a|[\d.]+)", said)[1]}


def test_frames_to_reach_graffs_final_training_success(tmp_path):
    groups = training_groups(tmp_path, [20, 40, 60, 60, 60])
    graff = learning_curve(groups["graff"], 100_000)
    assert [end for end, _ in graff] == [100_000, 200_000, 300_000, 400_000, 500_000]
    assert [round(value, 6) for _, value in graff] == [10.0, 20.0, 30.0, 40.0, 50.0]
    assert frames_to_reach(learning_curve(groups["dexvip"], 100_000), graff[-1][1]) == 300_000
    assert frames_to_reach(graff, graff[-1][1]) == 500_000
    answer = speed_answer(groups, "dexvip")
    assert speed_numbers(answer) == {"level": "50.0", "level_window_end": 500_000,
                                     "reached": {"dexvip": (1, 300_000), "graff": (2, 500_000)}, "ratio": "0.60"}
    assert verdicts(answer) == ["yes"]


def test_a_graff_that_never_grasped_leaves_nothing_to_reach(tmp_path):
    write_training(tmp_path, "graff", 0, [0, 0, 0])
    write_training(tmp_path, "dexvip", 0, [0, 20, 40])
    groups = group_runs([load_run(path) for path in sorted(tmp_path.iterdir())])
    answer = speed_answer(groups, "dexvip")
    assert numbers(statement(answer.removeprefix("**Speed of learning** "))) == [300, 0.0]  # window end (k), success
    assert verdicts(answer) == ["not tested: graff did not learn"]


def test_a_graff_that_trained_to_some_success_but_never_grasped_in_evaluation_is_no_level_to_reach(tmp_path):
    write_run(tmp_path, "dexvip", "none", 0, 1.0, 70.0)
    graff = write_run(tmp_path, "graff", "none", 0, 0.0, 0.0)
    (graff / "metrics.jsonl").write_text(json.dumps({"frames": 1000, "success_rate": 0.02}) + "\n")
    groups = group_runs([load_run(path) for path in sorted(tmp_path.iterdir())])
    (verdict,) = verdicts(speed_answer(groups, "dexvip"))
    assert verdict.startswith("not tested: graff") and numbers(verdict) == [12, 2.0]  # its episodes, its success


def test_a_reference_below_graffs_final_success_does_not_reach_it(tmp_path):
    groups = training_groups(tmp_path, [20, 30, 40, 45, 45])
    assert frames_to_reach(learning_curve(groups["dexvip"], 100_000), 50.0) is None
    answer = speed_answer(groups, "dexvip")
    speed = speed_numbers(answer)
    assert speed["reached"] == {"dexvip": (1, None), "graff": (2, 500_000)} and speed["ratio"] == "n/a"
    assert re.search(r"dexvip \(1 seed\): not reached \(by (\S+)\)", answer)[1] == "500k"
    assert verdicts(answer) == ["no, dexvip did not reach it"]


@pytest.mark.parametrize(("dexvip_success", "answer"), [(0.5, "yes, as high"), (0.0, "no, lower"), (1.0, "yes, higher")])
def test_the_success_answer_reads_the_interval_of_the_paired_difference(tmp_path, dexvip_success, answer):
    write_run(tmp_path / "sweep", "dexvip", "none", 0, dexvip_success, 70.0)
    write_run(tmp_path / "sweep", "graff", "none", 0, 0.5, 60.0)
    report = build(tmp_path, tmp_path / "sweep")
    paired = keyed(table(section(report, "Paired comparisons"), "dexvip vs"), "dexvip vs", "metric")
    low, high = numbers(paired["graff", "Success"]["mean paired difference [95% CI]"])[1:]
    assert (low <= 0 <= high) is (answer == "yes, as high")  # the interval the verdict reads
    assert [verdict.split(" (")[0] for verdict in verdicts(questions(report)["Success"])] == [answer]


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
    oracle_section = section(report, "The scripted oracle (reference for Functionality and Posture)")
    # The runs' objects it evaluated first: 1 of their 2.
    assert re.search(r"\((\d+) of their (\d+)\)", oracle_section).groups() == ("1", "2")
    rows = table(oracle_section, "object")
    assert [list(row.values()) for row in rows] == [
        ["cup_standin", "10", "80.0", "40.0", "12.5", "67.4"], ["apple", "10", "70.0", "50.0", "100.0", "69.2"],
        ["mug", "10", "0.0", "0.0", "–", "–"], ["overall", "30", "38.9", "31.9", "81.0", "66.4"]]
    assert f"oracle_results={oracle}" in report_command(report)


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
    oracle_section = section(report, "The scripted oracle (reference for Functionality and Posture)")
    cup = keyed(table(oracle_section, "object"), "object")["cup_standin"]
    assert list(cup.values()) == ["cup_standin", "10", "80.0", "40.0", "12.5", "67.4"]
    assert not any(argument.startswith("oracle_results=") for argument in report_command(report))


def test_report_names_noise_schedules_and_scores_objects_never_trained_on(tmp_path):
    """Two heavy-noise groups that differ only in their noise schedule stay apart (the paper's ``full`` unnamed),
    and a run's evaluations on a held-out object set are scored beside its training objects, per seed."""
    root, out = tmp_path / "sweep", tmp_path / "report"
    held_out_objects = ("apple_heldout", "bowl_heldout")
    for seed, held_out_success in ((0, 0.0), (1, 0.5)):
        run_dir = write_run(root, "dexvip", "none", seed, success_rate=1.0, posture=70.0)
        write_unseen_evaluation(run_dir, "heldout_contactdb", held_out_objects, held_out_success, seed)
        write_run(root, "dexvip", "heavy", seed, success_rate=0.5, posture=60.0, noise_schedule="full")
        write_run(root, "dexvip", "heavy", seed, success_rate=1.0, posture=60.0,
                  noise_schedule="success_every_object_deadline")
    run(report_config(f"dirs=[{root}]", f"out_dir={out}", "resamples=200"))
    index = (out / "README.md").read_text()
    curriculum = "dexvip (noise heavy, schedule success_every_object_deadline)"
    summary = keyed(table(section(index, "Summary"), "method"), "method")
    assert {name: numbers(row["Success"])[0] for name, row in summary.items()} == {
        "dexvip": 100.0, "dexvip (noise heavy)": 50.0, curriculum: 100.0}
    assert sorted(verdicts(questions(index)["Under noise"])) == sorted(
        ["dexvip (noise heavy): no, lower", f"{curriculum}: yes, as high (the interval of the paired difference holds 0)"])
    _, rows = summary_csv(out / "summary.csv")
    assert sorted((row["noise"], row["noise_schedule"]) for row in rows) == [
        ("heavy", "full"), ("heavy", "success_every_object_deadline"), ("none", "")]
    unseen_text = section(index, "Objects never trained on")
    unseen = keyed(table(unseen_text, "method"), "method", "metric")
    trained, held_out = unseen["dexvip: trained objects", "Success"], unseen[
        "dexvip: heldout_contactdb (never trained on)", "Success"]
    assert (trained["per seed"], int(trained["episodes"])) == ("100.0, 100.0", 24)
    assert (held_out["per seed"], int(held_out["seeds"]), int(held_out["episodes"])) == ("0.0, 50.0", 2, 24)
    assert numbers(held_out["mean [CI]"])[0] == 25.0
    per_object = keyed(table_after(unseen_text, "**dexvip: heldout_contactdb"), "object")
    assert {name: numbers(row["Success"])[0] for name, row in per_object.items()} == {
        "apple_heldout": 25.0, "bowl_heldout": 25.0}
    # The noisy groups were never evaluated on other objects.
    assert not any(name.startswith("dexvip (noise") for name, _ in unseen)


def test_the_compact_tables_beside_a_report_write_the_same_report_without_the_run_folders(compared, tmp_path):
    write_unseen_evaluation(compared / "dexvip-full-none-0", "heldout_contactdb", ("apple_heldout",), 0.5, 0)
    # No TSNE of human poses and fewer resamples than the report's (rliable's IQM interval is most of its time).
    with_priors = ["priors_file=no_priors.json", "resamples=200"]
    first, again = tmp_path / "first", tmp_path / "again"
    build_report(OmegaConf.to_object(report_config(f"dirs=[{compared}]", f"out_dir={first}", *with_priors)))
    assert sorted(p.name for p in first.iterdir() if p.suffix != ".png") == [
        "README.md", "episodes.csv", "final_poses.npz", "runs.json", "summary.csv", "training.csv"]
    build_report(OmegaConf.to_object(report_config(f"tables={first}", f"out_dir={again}", *with_priors)))
    original, rebuilt = (first / "README.md").read_text(), (again / "README.md").read_text()
    assert rebuilt.splitlines()[2] == f"7 runs from the compact tables in {first}; reference method dexvip."
    titles = [line[3:] for line in original.splitlines() if line.startswith("## ")]
    assert "Objects never trained on" in titles
    for title in titles:
        if title != "Reproduce":
            assert section(rebuilt, title) == section(original, title), title
    # The training commands and code versions come through; the first command names the tables.
    commands = "The runs' training commands"
    assert section(rebuilt, "Reproduce").split(commands)[1] == section(original, "Reproduce").split(commands)[1]
    assert report_command(rebuilt) == [f"tables={first}", f"out_dir={again}", *with_priors]
    assert report_command(original, 1) == [f"tables={first}", f"out_dir={first}", *with_priors]
    assert (again / "summary.csv").read_text() == (first / "summary.csv").read_text()
    assert sorted(p.name for p in again.glob("*.png")) == sorted(p.name for p in first.glob("*.png"))
    runs = {run.path.name: run for run in read_compact(first)}
    for path in sorted(compared.iterdir()):
        original_run = load_run(path)
        assert runs[path.name].poses.keys() == original_run.poses.keys()
        for key, array in original_run.poses.items():
            np.testing.assert_array_equal(runs[path.name].poses[key], array)
    # Written again in place, the tables are unchanged.
    build_report(OmegaConf.to_object(report_config(f"tables={again}", f"out_dir={again}", *with_priors)))
    for name in ("runs.json", "episodes.csv", "training.csv"):
        assert (again / name).read_text() == (first / name).read_text(), name


@pytest.mark.parametrize(("overrides", "message"), [
    (["dirs=[{sweep}]", "tables={sweep}"], "give dirs=[<sweep or run dir>,...] or tables=<a report's folder>, one of the two"),
    ([], "give dirs=[<sweep or run dir>,...] or tables=<a report's folder>, one of the two"),
    (["tables={sweep}"], "{sweep}: not the report's compact tables (no runs.json, episodes.csv, training.csv, final_poses.npz)"),
])
def test_a_report_from_both_sources_none_or_a_folder_without_tables_is_one_line(compared, overrides, message):
    with pytest.raises(SystemExit) as exit_info:
        run(report_config(*(o.format(sweep=compared) for o in overrides)))
    assert str(exit_info.value.code) == "report: " + message.format(sweep=compared)


def test_a_questions_figure_shows_each_seeds_value_of_the_groups_it_compares(compared, tmp_path):
    groups = group_runs([load_run(path) for path in sorted(compared.iterdir())])
    assert seed_values(groups["dexvip"], "success") == [100.0, 100.0]
    assert seed_values(groups["graff"], "posture") == []  # no successful grasp, no Posture
    assert plot_seed_values(groups, ["dexvip", "graff"], "posture", tmp_path / "posture.png", "") is None
    assert plot_seed_values(groups, ["dexvip", "graff"], "success", tmp_path / "success.png", "") == "success.png"
    with Image.open(tmp_path / "success.png") as image:
        assert image.width > 300 and image.height > 200
    # Two noisy groups that differ only in their schedule are two bars of the metrics figure, not one.
    write_run(compared, "dexvip", "heavy", 0, 1.0, 50.0, noise_schedule="full")
    write_run(compared, "dexvip", "heavy", 0, 0.0, 50.0, noise_schedule="success_every_object_deadline")
    runs = [load_run(path) for path in sorted(compared.iterdir())]
    assert sorted({r.noise_label for r in runs}) == ["heavy", "heavy, schedule success_every_object_deadline", "none"]
