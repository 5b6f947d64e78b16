"""The README's picture: the scripted oracle holding a real ContactDB object, beside a quickstart learning curve.

    python docs/figures/overview.py outputs/runs/<quickstart run> [--object door_knob] [--out docs/images/overview.png]

The frame is the arena's third-person camera at the last step of one oracle episode (yaw 0, the default
world); the curve is the run's training success rate per 100k-frame window (``metrics.jsonl``).
"""

from __future__ import annotations

import argparse
import json
import os
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np
from hydra import compose, initialize_config_dir

from dexvip import paths
from dexvip.evaluation.oracle_lift import register_configs
from dexvip.sim.oracle import OracleParams, OraclePolicy
from dexvip.sim.world import load_assets, make_world


def oracle_frame(object_name: str, size: int = 480) -> np.ndarray:
    register_configs()
    with initialize_config_dir(config_dir=str(paths.conf_dir()), version_base="1.3"):
        cfg = compose("oracle", overrides=["objects=custom", f"objects.names=[{object_name}]"])
    env = make_world(cfg.env, cfg.obs, load_assets(cfg.objects), seed=0)
    params = OracleParams.from_config(cfg.oracle)
    oracle = OraclePolicy(env.task, params)
    env.task.select_next_episode(0, 0.0)
    timestep = env.reset()
    while not timestep.last():
        timestep = env.step(oracle(env.physics))
    return env.physics.render(height=size, width=size, camera_id="third_person")


def success_windows(run_dir: Path, window: int = 100_000) -> tuple[np.ndarray, np.ndarray]:
    rows = [json.loads(line) for line in (run_dir / "metrics.jsonl").read_text().splitlines() if line.strip()]
    frames = np.array([r["frames"] for r in rows])
    success = np.array([r["success_rate"] for r in rows])
    starts = np.arange(0, frames[-1], window)
    means = np.array([success[(frames > s) & (frames <= s + window)].mean() for s in starts])
    return (starts + window / 2) / 1e6, means


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run_dir", type=Path)
    parser.add_argument("--object", default="door_knob")
    parser.add_argument("--out", type=Path, default=Path("docs/images/overview.png"))
    args = parser.parse_args()
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (left, right) = plt.subplots(1, 2, figsize=(9, 4), gridspec_kw={"width_ratios": [1, 1.3]})
    left.imshow(oracle_frame(args.object))
    left.set_axis_off()
    left.set_title(f"the scripted oracle holding the ContactDB {args.object}", fontsize=9)
    x, y = success_windows(args.run_dir)
    right.plot(x, y, marker=".")
    right.set_xlabel("frames (millions)")
    right.set_ylabel("training success rate (per 100k frames)")
    right.set_title("experiment=quickstart (one seed, one collector process)", fontsize=9)
    right.set_ylim(0, 1)
    right.grid(alpha=0.3)
    fig.tight_layout()
    args.out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.out, dpi=110)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
