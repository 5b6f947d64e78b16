"""Success and lift on one object at each kept checkpoint of some runs: which checkpoints of a run grasp it.

    python bench/object_checkpoints.py --object cup_standin --out outputs/cup_checkpoints \
        "heavy_s0_adaptive=outputs/sweeps/noise_seeds_asym_lr_adaptive/noise_heavy-seed0" ... [--noise none]

For every ``<run>/checkpoints/frames_*.pt`` (from ``--from`` frames on) it runs ``python -m dexvip.evaluate`` on
``--episodes`` episodes of the object (the test yaws, no stability test, noise as trained unless ``--noise``)
into ``<out>/<label>_<frames>[_under_<noise>]/``, skipping those already there (rerun after an interruption),
then prints a table: success % (lift %) per run and checkpoint.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path


def evaluation_dir(out: Path, label: str, frames: int, noise: str | None) -> Path:
    return out / (f"{label}_{frames:07d}" + (f"_under_{noise}" if noise else ""))


def evaluate(checkpoint: Path, object_name: str, episodes: int, noise: str | None, out_dir: Path) -> None:
    command = [sys.executable, "-m", "dexvip.evaluate", f"checkpoint={checkpoint}", f"episodes_per_object={episodes}",
               f"only_objects=[{object_name}]", "workers=1", "stability=false", f"out_dir={out_dir}"]
    command += [f"noise={noise}"] if noise else []
    subprocess.run(command, check=True, env={**os.environ, "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")})


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("runs", nargs="+", help="label=run_dir")
    parser.add_argument("--object", required=True, dest="object_name")
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("--episodes", type=int, default=20)
    parser.add_argument("--noise", default=None, help="evaluate under this noise instead of the run's own")
    parser.add_argument("--from", type=int, default=0, dest="start",
                        help="only checkpoints at or after this many frames (e.g. those a resumed copy added)")
    args = parser.parse_args(argv)
    table: dict[str, dict[int, str]] = {}
    for spec in args.runs:
        label, run_dir = spec.split("=", 1)
        for checkpoint in sorted(Path(run_dir, "checkpoints").glob("frames_*.pt")):
            frames = int(checkpoint.stem.split("_")[1])
            if frames < args.start:
                continue
            out_dir = evaluation_dir(args.out, label, frames, args.noise)
            if not (out_dir / "results.json").is_file():
                evaluate(checkpoint, args.object_name, args.episodes, args.noise, out_dir)
            overall = json.loads((out_dir / "results.json").read_text())["overall"]
            table.setdefault(label, {})[frames] = f"{overall['success']:.0f} ({overall['lift_rate']:.0f})"
    columns = sorted({frames for row in table.values() for frames in row})
    print(f"{args.object_name}: success % (lift %) of {args.episodes} episodes"
          + (f" under noise={args.noise}" if args.noise else ", noise as trained"))
    print("| run | " + " | ".join(f"{frames / 1e6:.1f}M" for frames in columns) + " |")
    print("|---|" + "---|" * len(columns))
    for label, row in table.items():
        print(f"| {label} | " + " | ".join(row.get(frames, "") for frames in columns) + " |")


if __name__ == "__main__":
    main()
