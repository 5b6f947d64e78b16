"""The evaluation's printed text: the per-object table, the one-line summary (``success=… stability=…
functionality=… posture=…``, the last line printed), the speed line, the robustness grid's success table and
the mean ± std over a sweep's runs. Undefined values print as ``nan``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

from dexvip.evaluation.metrics import METRICS
from dexvip.evaluation.rollout import Evaluation


def _number(value: float, width: int, digits: int = 1) -> str:
    return f"{'nan':>{width}}" if value is None or not math.isfinite(value) else f"{value:>{width}.{digits}f}"


def format_table(per_object: dict, overall: dict) -> str:
    header = f"{'object':<16}{'episodes':>9}{'success':>9}{'stability':>10}{'function.':>10}{'posture':>9}" \
             f"{'lift':>7}{'reward':>10}{'diverged':>9}"
    lines = [header]
    for name, s in [*per_object.items(), ("overall", overall)]:
        lines.append(
            f"{name:<16}{s['episodes']:>9}{_number(s['success'], 9)}{_number(s['stability'], 10)}"
            f"{_number(s['functionality'], 10)}{_number(s['posture'], 9)}{_number(s['lift_rate'], 7)}"
            f"{_number(s['episode_reward'], 10, 2)}{s['diverged']:>9}"
        )
    return "\n".join(lines)


def summary_line(overall: dict) -> str:
    return " ".join(f"{key}={_number(overall[key], 0)}" for key in METRICS)


def speed_line(evaluation: Evaluation) -> str:
    n = len(evaluation.records)
    return (f"evaluated {n} episodes of {evaluation.protocol.total_steps} steps in {evaluation.seconds:.1f} s: "
            f"{evaluation.episodes_per_second:.2f} episodes/s, "
            f"{evaluation.episodes_per_second * evaluation.protocol.total_steps:.0f} steps/s "
            f"({evaluation.worlds} worlds x {evaluation.workers} workers)")


def report_evaluation(evaluation: Evaluation, out_dir: Path, unseen_objects: Sequence[str] = ()) -> None:
    """The per-object table, the speed and where the results are; ``unseen_objects``: those the policy never
    trained on (``objects=<option>``), named above the table."""
    if unseen_objects:
        seen = [name for name in evaluation.per_object if name not in unseen_objects]
        print(f"objects never trained on: {', '.join(unseen_objects)}; seen in training: {', '.join(seen) or 'none'}")
    print(format_table(evaluation.per_object, evaluation.overall))
    print(speed_line(evaluation))
    print(f"results: {out_dir}")


def format_robustness(grid: dict) -> str:
    scales = grid["scales"]
    lines = [f"success (%) by object mass (rows, kg) and scale (columns), {grid['episodes_per_object']} episodes "
             f"per object per cell", f"{'mass':>8}" + "".join(f"{s:>8.2f}" for s in scales)]
    for mass in grid["masses"]:
        row = {c["scale"]: c["overall"]["success"] for c in grid["cells"] if c["mass"] == mass}
        lines.append(f"{mass:>8.2f}" + "".join(_number(row[s], 8) for s in scales))
    return "\n".join(lines)


def format_sweep(aggregate: dict, runs: int, episodes: int) -> str:
    """Each metric's mean ± std over the ``runs`` runs of a sweep (``aggregate``:
    :func:`dexvip.evaluation.metrics.aggregate_summaries` of their overall metrics), ``episodes`` in all."""
    lines = [f"over {runs} runs ({episodes} episodes):"]
    lines += [f"  {key:<15} {_number(value['mean'], 8, 2)} ± {_number(value['std'], 0, 2)}  (runs {value['runs']})"
              for key, value in aggregate.items()]
    return "\n".join(lines)
